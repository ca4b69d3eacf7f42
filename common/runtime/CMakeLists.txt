# hipode_runtime: process start-up shared by every executable, and child processes
# (hipode-launch, whole-process tests).
add_library(hipode_runtime STATIC process_setup.cpp child_process.cpp announce.cpp)
target_include_directories(hipode_runtime PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_compile_options(hipode_runtime PRIVATE ${HIPODE_WARNINGS})

# hipode_build_stamp: runtime::build_commit() (build_stamp.hpp), rewritten by
# cmake/build_stamp.cmake at every build, only when the commit changed.
set(HIPODE_BUILD_STAMP_CPP ${CMAKE_CURRENT_BINARY_DIR}/build_stamp.cpp)
add_custom_target(hipode_build_stamp_source
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${HIPODE_BUILD_STAMP_CPP}
          -P ${PROJECT_SOURCE_DIR}/cmake/build_stamp.cmake
  BYPRODUCTS ${HIPODE_BUILD_STAMP_CPP}
  COMMENT "build stamp: the commit of the programs an experiment runs")
add_library(hipode_build_stamp STATIC ${HIPODE_BUILD_STAMP_CPP})
add_dependencies(hipode_build_stamp hipode_build_stamp_source)
target_include_directories(hipode_build_stamp PUBLIC ${PROJECT_SOURCE_DIR}/common)
