#pragma once
// Which build computed something: the instruction set every file was compiled for (CMakeLists.txt,
// HIPODE_ISA) and the compiler. Two builds that differ in either sum in other orders, so their
// floats differ; the datasets and the experiment's records carry this so that the two never mix.
#include <string>

namespace hipode::runtime {

inline std::string build_isa() {
#if defined(HIPODE_BUILD_ISA)
  return HIPODE_BUILD_ISA;
#else
  return "unknown";
#endif
}

inline std::string compiler_version() { return __VERSION__; }

// "x86-64-v3, gcc 12.2.0": the value of a dataset's "build" metadata.
inline std::string build_description() { return build_isa() + ", gcc " + compiler_version(); }

}  // namespace hipode::runtime
