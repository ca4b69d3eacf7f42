# Inputs the fuzzers of tests/fuzz/ once crashed on (tests/fuzz/regressions/<target>/), fed to the
# same readers in the normal build: each must now be refused with the reader's own error.
add_executable(hipode_fuzz_regressions_test fuzz_regressions_test.cpp)
target_link_libraries(hipode_fuzz_regressions_test PRIVATE hipode_nn hipode_bus hipode_pipeline hipode_experiment
                      GTest::gtest_main)
target_compile_definitions(hipode_fuzz_regressions_test PRIVATE HIPODE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(hipode_fuzz_regressions_test PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})
gtest_discover_tests(hipode_fuzz_regressions_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS robustness)
