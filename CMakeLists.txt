cmake_minimum_required(VERSION 3.22)
project(hipode VERSION 0.1.0 LANGUAGES C CXX)

# hipode: HIPODE data augmentation for offline RL as a DDS pipeline.
# Every dependency comes from Debian's packages; see README.md and .ci/run.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Debian's packages export only config NONE; map Release onto it.
set(CMAKE_MAP_IMPORTED_CONFIG_RELEASE "NONE;Release;")
set(CMAKE_MAP_IMPORTED_CONFIG_RELWITHDEBINFO "NONE;RelWithDebInfo;Release;")
set(CMAKE_MAP_IMPORTED_CONFIG_DEBUG "NONE;Debug;")

# The instruction set: "auto" (the default) takes x86-64-v4 (AVX-512) where the CPU has it, else
# x86-64-v3 (AVX2 + FMA, which the training code needs to be fast). Both compute the same floats: the
# numeric code defines one arithmetic whatever the vector width (common/runtime/build_info.hpp), so
# the choice is speed alone (AVX-512 trains about twice as fast: docs/speed.md). A build below v3
# computes other floats; its files and records are refused beside these (docs/evidence.md).
set(HIPODE_ISA "auto" CACHE STRING "the -march every file is compiled for: auto (default: x86-64-v4 if this CPU has it, else x86-64-v3), x86-64-v3, x86-64-v4, native, ...")
include(cmake/CheckIsa.cmake)  # resolves "auto" and refuses what this CPU cannot run
# No FMA contraction: whether GCC fuses an a * b + c of element-wise code depends on how it vectorised
# and optimised the loop (a sanitized build of the same source trained to other bits with contraction
# on); off, every fused multiply-add is one the source writes (the GEMM kernels, Eigen's exp and tanh).
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-march=${HIPODE_MARCH}> $<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off>)
add_compile_definitions(HIPODE_BUILD_ISA="${HIPODE_MARCH}")
# Eigen's "fast math" replaces sqrt by a reciprocal-square-root estimate and one Newton step, whose
# last bits differ between its AVX2 (12-bit estimate) and AVX-512 (14-bit) code: off, so every sqrt
# is correctly rounded and a seed trains the same networks on both (common/nn/portable_math.hpp).
add_compile_definitions(EIGEN_FAST_MATH=0)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

# Sanitized builds (deploy/test.sh --sanitize, --tsan; each in its own build folder): every target
# of ours instrumented, the system libraries (DDS vendors, MuJoCo, HDF5) as Debian ships them.
set(HIPODE_SANITIZE "" CACHE STRING "sanitizers for our code: empty, address,undefined, or thread")
if(HIPODE_SANITIZE)
  add_compile_options(-fsanitize=${HIPODE_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${HIPODE_SANITIZE})
  if(HIPODE_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)  # a finding fails the test that met it
  endif()
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

include(cmake/Dependencies.cmake)

# Warnings for our own code only (generated code is compiled without them).
set(HIPODE_WARNINGS -Wall -Wextra -Wno-unused-parameter)

enable_testing()

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(producers)
add_subdirectory(augmenters)
add_subdirectory(consumers)
add_subdirectory(deploy/launcher)
add_subdirectory(tools)
add_subdirectory(experiments)
add_subdirectory(tests)
