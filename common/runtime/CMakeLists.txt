# hipode_runtime: process start-up shared by every executable, and child processes
# (hipode-launch, whole-process tests).
add_library(hipode_runtime STATIC process_setup.cpp child_process.cpp announce.cpp)
target_include_directories(hipode_runtime PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_compile_options(hipode_runtime PRIVATE ${HIPODE_WARNINGS})
