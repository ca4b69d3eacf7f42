# The Python door: libhipode_capi.so (capi/hipode_capi.h, the C ABI of the bus) and the package
# hipode/ (ctypes over it), both put into <build>/python/hipode/ so that
#   PYTHONPATH=build/python python3 -c "import hipode"
# works from the build tree. Target hipode_python builds both; `all` includes it.
add_library(hipode_capi SHARED capi/hipode_capi.cpp)
# hipode_tasks is built position-independent already; the learners' header-only evaluation seeds
# need no library (nn/learners/evaluation_seed.hpp).
target_link_libraries(hipode_capi PRIVATE hipode_bus hipode_stats hipode::tasks nlohmann_json::nlohmann_json Eigen3::Eigen)
target_include_directories(hipode_capi PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/capi)
target_compile_options(hipode_capi PRIVATE ${HIPODE_WARNINGS})
# Only the C ABI is exported; the C++ inside stays private to the library.
set_target_properties(hipode_capi PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/hipode
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_definitions(hipode_capi PRIVATE "HIPODE_CAPI_EXPORT=__attribute__((visibility(\"default\")))")

set(HIPODE_PYTHON_FILES __init__.py _capi.py)
set(HIPODE_PYTHON_COPIES "")
foreach(f ${HIPODE_PYTHON_FILES})
  add_custom_command(
    OUTPUT ${CMAKE_BINARY_DIR}/python/hipode/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/hipode/${f} ${CMAKE_BINARY_DIR}/python/hipode/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hipode/${f})
  list(APPEND HIPODE_PYTHON_COPIES ${CMAKE_BINARY_DIR}/python/hipode/${f})
endforeach()
add_custom_target(hipode_python ALL DEPENDS hipode_capi ${HIPODE_PYTHON_COPIES})
