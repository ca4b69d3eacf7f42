# Tests of common/actors: task episodes recorded as D4RL rows.
add_executable(hipode_actors_tests rollout_test.cpp)
target_link_libraries(hipode_actors_tests PRIVATE hipode::actors GTest::gtest_main)
target_compile_options(hipode_actors_tests PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})
gtest_discover_tests(hipode_actors_tests DISCOVERY_TIMEOUT 60)
