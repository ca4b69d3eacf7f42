# Benchmarks: programs that print figures (--json for one JSON object), not tests.

# --- hipode-bench-env (tasks): env steps/s beside mujoco-testspeed ---
add_executable(hipode-bench-env bench_env.cpp)
target_link_libraries(hipode-bench-env PRIVATE hipode::tasks hipode::actors CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(hipode-bench-env PRIVATE ${HIPODE_WARNINGS})
target_compile_definitions(hipode-bench-env PRIVATE HIPODE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# --- hipode-bench-train (nn): learner steps/s, GFLOP/s vs FMA peak, PyTorch TD3+BC peer ---
add_executable(hipode-bench-train bench_train.cpp)
target_link_libraries(hipode-bench-train PRIVATE hipode_learners hipode_runtime CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(hipode-bench-train PRIVATE
  HIPODE_TORCH_PEER="${CMAKE_CURRENT_SOURCE_DIR}/torch_td3bc_step.py")
target_compile_options(hipode-bench-train PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})

# --- hipode-bench-bus (bus): stream throughput per vendor pair and batch, beside ddsperf ---
add_executable(hipode-bench-bus bench_bus.cpp)
target_link_libraries(hipode-bench-bus PRIVATE hipode_bus hipode_test_support CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(hipode-bench-bus PRIVATE HIPODE_QOS_DIR="${PROJECT_SOURCE_DIR}/deploy/qos")
add_dependencies(hipode-bench-bus hipode-send-pattern hipode-verify-stream)
target_compile_options(hipode-bench-bus PRIVATE ${HIPODE_WARNINGS})

# --- hipode-bench-augment (augmenters): HIPODE training/generation speed vs PyTorch, 1/2/4 shards ---
if(TARGET hipode_actors)
  add_executable(hipode-bench-augment bench_augment.cpp)
  target_link_libraries(hipode-bench-augment PRIVATE hipode_augment hipode::actors hipode_runtime
    hipode_test_support CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_definitions(hipode-bench-augment PRIVATE
    HIPODE_TORCH_HIPODE_PEER="${CMAKE_CURRENT_SOURCE_DIR}/torch_hipode_step.py")
  add_dependencies(hipode-bench-augment hipode-augment)
  target_compile_options(hipode-bench-augment PRIVATE ${HIPODE_WARNINGS})
endif()

# --- hipode-bench-soak (bus): memory of producer, shard and learner readers over a long stream ---
add_executable(hipode-bench-soak bench_soak.cpp)
target_link_libraries(hipode-bench-soak PRIVATE hipode_bus hipode_plot hipode_test_support CLI11::CLI11
  nlohmann_json::nlohmann_json spdlog::spdlog)
add_dependencies(hipode-bench-soak hipode-send-pattern)
target_compile_options(hipode-bench-soak PRIVATE ${HIPODE_WARNINGS})

# --- hipode-bench-pipeline (processes): a file -> hipode-produce -> 3 hipode-learn replays, + 2 synthetic streams ---
if(TARGET hipode_actors)
  add_executable(hipode-bench-pipeline bench_pipeline.cpp)
  target_link_libraries(hipode-bench-pipeline PRIVATE hipode::actors hipode_bus hipode_runtime hipode_test_support
    CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_definitions(hipode-bench-pipeline PRIVATE HIPODE_QOS_DIR="${PROJECT_SOURCE_DIR}/deploy/qos")
  add_dependencies(hipode-bench-pipeline hipode-produce hipode-learn)
  target_compile_options(hipode-bench-pipeline PRIVATE ${HIPODE_WARNINGS})
endif()

# --- hipode-bench-fastdds-peer: Fast DDS's own stream rate on fastdds.xml, bench-bus's Fast DDS peer ---
add_executable(hipode-bench-fastdds-peer fastdds_peer.cpp)
target_link_libraries(hipode-bench-fastdds-peer PRIVATE fastrtps CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(hipode-bench-fastdds-peer PRIVATE HIPODE_QOS_DIR="${PROJECT_SOURCE_DIR}/deploy/qos")
target_compile_options(hipode-bench-fastdds-peer PRIVATE ${HIPODE_WARNINGS})
add_dependencies(hipode-bench-bus hipode-bench-fastdds-peer)
