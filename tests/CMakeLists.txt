# Tests mirror the sources: tests/<area>/ tests common/<area>/ and the stages.
# Benchmarks (programs that print figures, not tests) live in tests/bench/.
include(GoogleTest)
# ctest deadlines: HIPODE_TIMEOUT_<seconds>, 4 times longer in sanitized builds (deploy/test.sh
# --sanitize, --tsan), whose code runs 2-5 times slower (tests/support/process.hpp scales the tests'
# own waits the same way).
set(HIPODE_TIMEOUT_SCALE 1)
if(HIPODE_SANITIZE)
  set(HIPODE_TIMEOUT_SCALE 4)
endif()
foreach(seconds 120 180 240 300 600)
  math(EXPR HIPODE_TIMEOUT_${seconds} "${seconds} * ${HIPODE_TIMEOUT_SCALE}")
endforeach()
add_subdirectory(support)
foreach(area bus nn tasks data actors producers pipeline augment bench stats plot experiments robustness hosts dashboard python)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
