# Bus tests: in-process (bus_test) and whole processes over loopback (stream_process_test).
add_executable(hipode_bus_test bus_test.cpp)
target_link_libraries(hipode_bus_test PRIVATE hipode_bus hipode_test_support GTest::gtest_main)
gtest_discover_tests(hipode_bus_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS bus TIMEOUT ${HIPODE_TIMEOUT_120})

add_executable(hipode_stream_process_test stream_process_test.cpp)
target_link_libraries(hipode_stream_process_test PRIVATE hipode_bus hipode_test_support GTest::gtest_main)
add_dependencies(hipode_stream_process_test hipode-send-pattern hipode-verify-stream)
gtest_discover_tests(hipode_stream_process_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "bus;process" TIMEOUT ${HIPODE_TIMEOUT_300})

# Two hosts on one machine (network namespaces), cross-vendor, --network any.
add_test(NAME Bus.TwoHostsOverVeth
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/two_hosts_test.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_BINARY_DIR}/test-logs)
set_tests_properties(Bus.TwoHostsOverVeth PROPERTIES LABELS "bus;process" TIMEOUT ${HIPODE_TIMEOUT_240} SKIP_RETURN_CODE 77)

# DDS Security on each vendor: secured pipeline with an uncertified intruder, another CA, missing
# permissions, tampered permissions, an expired certificate, mixed vendors refused (domains 220..229).
add_executable(hipode_security_test security_test.cpp)
target_link_libraries(hipode_security_test PRIVATE hipode_bus hipode_test_support nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_options(hipode_security_test PRIVATE ${HIPODE_WARNINGS})
target_compile_definitions(hipode_security_test PRIVATE HIPODE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(hipode_security_test hipode-send-pattern hipode-verify-stream hipode-launch hipode-produce
  hipode-augment hipode-learn hipode-collect)
gtest_discover_tests(hipode_security_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS security TIMEOUT ${HIPODE_TIMEOUT_180})
