add_library(hipode_test_support STATIC process.cpp)
target_include_directories(hipode_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_definitions(hipode_test_support PUBLIC
  HIPODE_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
  HIPODE_TEST_LOG_ROOT="${CMAKE_BINARY_DIR}/test-logs")
target_link_libraries(hipode_test_support PUBLIC hipode_runtime GTest::gtest)

# A headless chromium driven over its DevTools protocol, for tests of web pages (browser.hpp).
add_library(hipode_test_browser STATIC browser.cpp)
target_link_libraries(hipode_test_browser PUBLIC hipode_test_support nlohmann_json::nlohmann_json PRIVATE Boost::headers)
