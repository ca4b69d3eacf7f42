# Pipeline tests: hipode-produce, hipode-record and hipode-collect as whole processes over
# loopback DDS (domains 101..111), and hipode-send-pattern for a bad batch, plus the hipode_dataset_stream library in process.
if(TARGET hipode_data_rollout AND TARGET hipode_learners)
  add_executable(hipode_pipeline_test pipeline_test.cpp)
  target_link_libraries(hipode_pipeline_test PRIVATE
    hipode_dataset_stream hipode::data_rollout hipode_learners hipode_test_support GTest::gtest_main)
  target_compile_options(hipode_pipeline_test PRIVATE ${HIPODE_WARNINGS})
  add_dependencies(hipode_pipeline_test hipode-produce hipode-record hipode-collect hipode-send-pattern)
  target_compile_definitions(hipode_pipeline_test PRIVATE HIPODE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(hipode_pipeline_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "pipeline;process" TIMEOUT 120)
endif()
