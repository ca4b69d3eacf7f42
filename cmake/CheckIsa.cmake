# Resolves HIPODE_ISA into HIPODE_MARCH (the -march every file is compiled for) and refuses, at
# configure time, one this machine cannot run: otherwise every binary would die of SIGILL on its
# first vector instruction, far from the cause. "auto" takes the widest of x86-64-v4 and x86-64-v3
# this CPU runs; both compute the same floats (common/runtime/build_info.hpp).
function(hipode_cpu_runs level result)
  set(_probe "${CMAKE_BINARY_DIR}/CMakeFiles/hipode_isa_probe_${level}.cpp")
  file(WRITE "${_probe}"
    "int main() { __builtin_cpu_init(); return __builtin_cpu_supports(\"${level}\") ? 0 : 1; }\n")
  try_run(_runs _compiles "${CMAKE_BINARY_DIR}/CMakeFiles/hipode_isa_probe_${level}" "${_probe}"
          COMPILE_OUTPUT_VARIABLE _compile_output)
  if(NOT _compiles)
    message(FATAL_ERROR "HIPODE_ISA: the compiler cannot check this CPU for ${level}:\n${_compile_output}")
  endif()
  if(_runs EQUAL 0)
    set(${result} TRUE PARENT_SCOPE)
  else()
    set(${result} FALSE PARENT_SCOPE)
  endif()
endfunction()

if(HIPODE_ISA STREQUAL "auto")
  hipode_cpu_runs(x86-64-v4 _has_v4)
  if(_has_v4)
    set(HIPODE_MARCH x86-64-v4)
  else()
    set(HIPODE_MARCH x86-64-v3)
  endif()
else()
  set(HIPODE_MARCH ${HIPODE_ISA})
endif()

if(HIPODE_MARCH MATCHES "^x86-64-v[234]$")
  hipode_cpu_runs(${HIPODE_MARCH} _runs_march)
  if(NOT _runs_march)
    message(FATAL_ERROR
      "This CPU cannot run -march=${HIPODE_MARCH} (HIPODE_ISA=${HIPODE_ISA}; x86-64-v3 is AVX2, FMA, BMI2, MOVBE; "
      "see /proc/cpuinfo). Configure with -DHIPODE_ISA=x86-64-v2 to build anyway: it computes other floats, so "
      "its data files and scores will not match records of x86-64-v3 and above, and hipode-experiment will say so.")
  endif()
endif()
message(STATUS "hipode: compiling for -march=${HIPODE_MARCH} (HIPODE_ISA=${HIPODE_ISA})")
