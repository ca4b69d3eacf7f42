# Refuses, at configure time, an HIPODE_ISA this machine cannot run: otherwise every binary would
# die of SIGILL on its first vector instruction, far from the cause.
if(HIPODE_ISA MATCHES "^x86-64-v[234]$")
  set(_isa_probe "${CMAKE_BINARY_DIR}/CMakeFiles/hipode_isa_probe.cpp")
  file(WRITE "${_isa_probe}"
    "int main() { __builtin_cpu_init(); return __builtin_cpu_supports(\"${HIPODE_ISA}\") ? 0 : 1; }\n")
  try_run(_isa_runs _isa_compiles "${CMAKE_BINARY_DIR}/CMakeFiles/hipode_isa_probe" "${_isa_probe}"
          COMPILE_OUTPUT_VARIABLE _isa_compile_output)
  if(NOT _isa_compiles)
    message(FATAL_ERROR "HIPODE_ISA=${HIPODE_ISA}: the compiler cannot check this CPU for it:\n${_isa_compile_output}")
  endif()
  if(NOT _isa_runs EQUAL 0)
    message(FATAL_ERROR
      "This CPU cannot run HIPODE_ISA=${HIPODE_ISA} (x86-64-v3 is AVX2, FMA, BMI2, MOVBE; see /proc/cpuinfo). "
      "Configure with -DHIPODE_ISA=x86-64-v2 to build anyway; its data files and scores will not match "
      "records made with ${HIPODE_ISA}, and hipode-experiment will say so.")
  endif()
endif()
message(STATUS "hipode: compiling for -march=${HIPODE_ISA}")
