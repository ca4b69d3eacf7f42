# Unit tests of common/plot: the charts are drawn to temporary PNGs and read back with OpenCV.
add_executable(hipode_plot_test plot_test.cpp)
target_link_libraries(hipode_plot_test PRIVATE hipode_plot hipode_test_support opencv_core opencv_imgcodecs
  GTest::gtest_main)
target_include_directories(hipode_plot_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_options(hipode_plot_test PRIVATE ${HIPODE_WARNINGS})
gtest_discover_tests(hipode_plot_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS plot)
