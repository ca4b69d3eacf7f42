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

# One instruction set for every build, not -march=native: the same code compiled for another vector
# width sums in another order, and every data file and score downstream differs (docs/evidence.md).
# x86-64-v3 is AVX2+FMA, which the training code needs to be fast. "native" is allowed for speed on
# a CPU with more (AVX-512 has its own GEMM kernel), but its files will not match the records.
set(HIPODE_ISA "x86-64-v3" CACHE STRING "the -march every file is compiled for: x86-64-v3 (default), x86-64-v4, native, ...")
# FMA contraction is pinned too, so that a compiler whose default differs makes the same arithmetic.
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-march=${HIPODE_ISA}> $<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=fast>)
add_compile_definitions(HIPODE_BUILD_ISA="${HIPODE_ISA}")
include(cmake/CheckIsa.cmake)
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
