# hipode-experiment: experiment descriptions -> plan -> jobs -> records -> report.
add_library(hipode_experiment STATIC experiment.cpp runner.cpp report.cpp)
target_include_directories(hipode_experiment PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hipode_experiment PUBLIC nlohmann_json::nlohmann_json
                      PRIVATE hipode_runtime hipode_stats hipode_plot yaml-cpp spdlog::spdlog fmt::fmt xxhash::xxhash)
target_compile_options(hipode_experiment PRIVATE ${HIPODE_WARNINGS})

add_executable(hipode-experiment experiment_main.cpp)
target_link_libraries(hipode-experiment PRIVATE hipode_build_stamp hipode_experiment hipode_runtime spdlog::spdlog fmt::fmt)
target_compile_options(hipode-experiment PRIVATE ${HIPODE_WARNINGS})
