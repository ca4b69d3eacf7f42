#pragma once
// Which arithmetic computed something. Every build with AVX2 and FMA (x86-64-v3, x86-64-v4,
// native on such a CPU) performs the same one: the layer products (nn/gemm.hpp), sums and
// transcendentals (nn/portable_math.hpp) are defined whatever the vector width, and
// tests/nn/learners_test.cpp holds the bits a seed trains to. A build without them (x86-64-v2)
// computes other floats, and so may another compiler. The datasets' "build" metadata and the
// experiment's records carry this so that floats of two arithmetics never mix.
#include <string>

namespace hipode::runtime {

// Raised whenever a change makes a seed train to other bits on purpose (learners_test.cpp's
// digests change with it): files and records of the earlier arithmetic are then refused.
inline constexpr int kArithmeticVersion = 3;

// The -march every file was compiled for (CMakeLists.txt, HIPODE_ISA).
inline std::string build_isa() {
#if defined(HIPODE_BUILD_ISA)
  return HIPODE_BUILD_ISA;
#else
  return "unknown";
#endif
}

// "portable-fma 3" on every AVX2 + FMA build; else named after the instruction set.
inline std::string arithmetic() {
#if defined(__AVX2__) && defined(__FMA__)
  return "portable-fma " + std::to_string(kArithmeticVersion);
#else
  return build_isa() + " " + std::to_string(kArithmeticVersion);
#endif
}

inline std::string compiler_version() { return __VERSION__; }

// "portable-fma 3, gcc 12.2.0": the value of a dataset's "build" metadata.
inline std::string build_description() { return arithmetic() + ", gcc " + compiler_version(); }

}  // namespace hipode::runtime
