# Augmenters: HIPODE's models and the synthetic-data executable; see README.md here.
# hipode_augment: the methods behind one interface (method.hpp, registered in method.cpp): HIPODE
# (hipode/hipode_augmenter.*, hipode/hipode_method.cpp) and CABI (cabi/cabi.cpp); the task's true
# reward and termination (hipode/task_model.*). Usable in-process by tests and benchmarks.
add_library(hipode_augment STATIC method.cpp hipode/hipode_augmenter.cpp hipode/hipode_method.cpp
  hipode/task_model.cpp cabi/cabi.cpp)
target_include_directories(hipode_augment PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hipode_augment PUBLIC hipode_learners hipode::tasks nlohmann_json::nlohmann_json
  PRIVATE hipode_plot spdlog::spdlog)
target_compile_options(hipode_augment PRIVATE ${HIPODE_WARNINGS})

# hipode_fidelity: transitions measured against the true simulator (fidelity/*); hipode-fidelity
# is its executable, and hipode-augment adds its figures to diagnostics.json.
add_library(hipode_fidelity STATIC fidelity/fidelity.cpp)
target_include_directories(hipode_fidelity PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hipode_fidelity PUBLIC hipode::tasks hipode::data nlohmann_json::nlohmann_json
  PRIVATE hipode_stats)
target_compile_options(hipode_fidelity PRIVATE ${HIPODE_WARNINGS})

# hipode_augment_stage: hipode-augment's stage as a class (stage/augmenter_stage.*): receive or read
# a shard, train, generate, write and publish; runnable in a test's process.
add_library(hipode_augment_stage STATIC stage/augmenter_stage.cpp)
target_link_libraries(hipode_augment_stage PUBLIC hipode_augment hipode_bus nlohmann_json::nlohmann_json
  PRIVATE hipode_fidelity hipode_dataset_stream)
target_compile_options(hipode_augment_stage PRIVATE ${HIPODE_WARNINGS})

add_executable(hipode-augment augment_main.cpp)
target_link_libraries(hipode-augment PRIVATE hipode_build_stamp hipode_augment_stage hipode_runtime)
target_compile_options(hipode-augment PRIVATE ${HIPODE_WARNINGS})

add_executable(hipode-fidelity fidelity_main.cpp)
target_link_libraries(hipode-fidelity PRIVATE hipode_build_stamp hipode_fidelity hipode_dataset_stream hipode_runtime CLI11::CLI11
  spdlog::spdlog)
target_compile_options(hipode-fidelity PRIVATE ${HIPODE_WARNINGS})

# hipode_value_check: a trained HIPODE augmenter's V against the true return of its candidates
# (fidelity/value_check.*); hipode-value-check is its executable.
add_library(hipode_value_check STATIC fidelity/value_check.cpp)
target_link_libraries(hipode_value_check PUBLIC hipode_augment hipode_fidelity hipode::actors hipode_stats
  nlohmann_json::nlohmann_json)
target_compile_options(hipode_value_check PRIVATE ${HIPODE_WARNINGS})

add_executable(hipode-value-check value_check_main.cpp)
target_link_libraries(hipode-value-check PRIVATE hipode_build_stamp hipode_value_check hipode_dataset_stream hipode_runtime CLI11::CLI11)
target_compile_options(hipode-value-check PRIVATE ${HIPODE_WARNINGS})
