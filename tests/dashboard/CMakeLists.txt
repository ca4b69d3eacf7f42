# hipode-dashboard: its view and run-folder loading in process (Dashboard view), and the whole
# executable against a running pipeline in a real browser (Dashboard.*: headless chromium over
# its DevTools protocol; skipped, exit 77, without chromium).
add_executable(hipode_dashboard_view_test pipeline_view_test.cpp run_folder_test.cpp)
target_link_libraries(hipode_dashboard_view_test PRIVATE hipode_dashboard hipode_test_support GTest::gtest_main)
target_compile_options(hipode_dashboard_view_test PRIVATE ${HIPODE_WARNINGS})
gtest_discover_tests(hipode_dashboard_view_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "dashboard")

add_executable(hipode_dashboard_test dashboard_test.cpp)
target_link_libraries(hipode_dashboard_test PRIVATE hipode_test_browser hipode_bus nlohmann_json::nlohmann_json
                      Boost::headers GTest::gtest_main)
target_compile_options(hipode_dashboard_test PRIVATE ${HIPODE_WARNINGS})
target_compile_definitions(hipode_dashboard_test PRIVATE HIPODE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(hipode_dashboard_test hipode-dashboard hipode-launch hipode-make-datasets hipode-produce hipode-augment
                 hipode-learn hipode-collect hipode-record)
gtest_discover_tests(hipode_dashboard_test DISCOVERY_TIMEOUT 30
                     PROPERTIES LABELS "dashboard;process;browser" TIMEOUT ${HIPODE_TIMEOUT_300} SKIP_RETURN_CODE 77)
