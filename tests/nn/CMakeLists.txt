# Unit tests of common/nn (and its learners): one gtest binary, tests discovered by ctest.
add_executable(hipode_nn_tests
  adam_test.cpp
  checkpoint_test.cpp
  gemm_test.cpp
  layers_test.cpp
  mlp_test.cpp
  learners_test.cpp
  models_test.cpp)
target_link_libraries(hipode_nn_tests PRIVATE hipode_learners GTest::gtest_main)
target_compile_options(hipode_nn_tests PRIVATE ${HIPODE_WARNINGS})
gtest_discover_tests(hipode_nn_tests TEST_PREFIX "nn." DISCOVERY_TIMEOUT 60)
