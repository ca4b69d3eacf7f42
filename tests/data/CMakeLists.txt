add_executable(hipode_data_tests
  dataset_test.cpp
  d4rl_hdf5_test.cpp)
target_link_libraries(hipode_data_tests PRIVATE hipode::data GTest::gtest_main)
target_compile_options(hipode_data_tests PRIVATE ${HIPODE_WARNINGS})
gtest_discover_tests(hipode_data_tests DISCOVERY_TIMEOUT 60)

