# Unit tests of common/stats, on cases worked out by hand in the comments.
add_executable(hipode_stats_test statistics_test.cpp)
target_link_libraries(hipode_stats_test PRIVATE hipode_stats GTest::gtest_main)
target_compile_options(hipode_stats_test PRIVATE ${HIPODE_WARNINGS})
gtest_discover_tests(hipode_stats_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS stats)
