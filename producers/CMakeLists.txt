# Producers: executables that put transitions on the bus.
add_executable(hipode-send-pattern send_pattern_main.cpp)
target_link_libraries(hipode-send-pattern PRIVATE hipode_bus hipode_runtime)
target_compile_options(hipode-send-pattern PRIVATE ${HIPODE_WARNINGS})

# hipode-produce: a D4RL-format HDF5 file on the bus, sharded by episode.
add_executable(hipode-produce produce_main.cpp)
target_link_libraries(hipode-produce PRIVATE hipode_dataset_stream hipode_runtime)
target_compile_options(hipode-produce PRIVATE ${HIPODE_WARNINGS})

# hipode_collect: hipode-collect's stage as a class (collect/collector_stage.*), runnable in a test's process.
add_library(hipode_collect STATIC collect/collector_stage.cpp)
target_include_directories(hipode_collect PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hipode_collect PUBLIC hipode_bus nlohmann_json::nlohmann_json
  PRIVATE hipode_dataset_stream hipode::actors)
target_compile_options(hipode_collect PRIVATE ${HIPODE_WARNINGS})

# hipode-collect: policy rollouts in a task, to a D4RL-format file and/or the bus.
add_executable(hipode-collect collect_main.cpp)
target_link_libraries(hipode-collect PRIVATE hipode_build_stamp hipode_collect hipode::actors hipode_runtime)
target_compile_options(hipode-collect PRIVATE ${HIPODE_WARNINGS})

# hipode_behaviour: one behaviour-policy run (online SAC, checkpointed, resumable) as a class
# (behaviour/behaviour_run.*).
add_library(hipode_behaviour STATIC behaviour/behaviour_run.cpp)
target_include_directories(hipode_behaviour PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hipode_behaviour PUBLIC hipode_learners hipode::tasks
  PRIVATE hipode_plot nlohmann_json::nlohmann_json)
target_compile_options(hipode_behaviour PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})

# hipode-train-behaviour: its command line.
add_executable(hipode-train-behaviour train_behaviour_main.cpp)
target_link_libraries(hipode-train-behaviour PRIVATE hipode_behaviour hipode_runtime CLI11::CLI11)
target_compile_options(hipode-train-behaviour PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})
