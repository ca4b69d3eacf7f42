# Benchmarks: programs that print figures (--json for one JSON object), not tests.

# --- hipode-bench-env (tasks): env steps/s beside mujoco-testspeed ---
add_executable(hipode-bench-env bench_env.cpp)
target_link_libraries(hipode-bench-env PRIVATE hipode::tasks CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(hipode-bench-env PRIVATE ${HIPODE_WARNINGS})
