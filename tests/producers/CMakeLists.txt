# The producer executables run as processes (hipode-train-behaviour here; hipode-collect and
# hipode-produce are exercised by tests/pipeline).
add_executable(hipode_producers_test train_behaviour_test.cpp)
target_link_libraries(hipode_producers_test PRIVATE hipode_test_support hipode::actors nlohmann_json::nlohmann_json
  GTest::gtest_main)
target_compile_options(hipode_producers_test PRIVATE ${HIPODE_WARNINGS})
add_dependencies(hipode_producers_test hipode-train-behaviour)
gtest_discover_tests(hipode_producers_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS producers TIMEOUT ${HIPODE_TIMEOUT_300})
