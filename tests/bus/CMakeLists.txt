# Bus tests: in-process (bus_test) and whole processes over loopback (stream_process_test).
add_executable(hipode_bus_test bus_test.cpp)
target_link_libraries(hipode_bus_test PRIVATE hipode_bus hipode_test_support GTest::gtest_main)
gtest_discover_tests(hipode_bus_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS bus TIMEOUT 120)

add_executable(hipode_stream_process_test stream_process_test.cpp)
target_link_libraries(hipode_stream_process_test PRIVATE hipode_bus hipode_test_support GTest::gtest_main)
add_dependencies(hipode_stream_process_test hipode-send-pattern hipode-verify-stream)
gtest_discover_tests(hipode_stream_process_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "bus;process" TIMEOUT 300)
