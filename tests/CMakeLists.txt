# Tests mirror the sources: tests/<area>/ tests common/<area>/ and the stages.
# Benchmarks (programs that print figures, not tests) live in tests/bench/.
include(GoogleTest)
add_subdirectory(support)
foreach(area bus nn tasks data producers pipeline augment bench stats plot experiments robustness)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
