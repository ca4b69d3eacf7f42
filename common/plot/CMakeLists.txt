# hipode_plot: PNG line, band and interval charts and histograms for run folders (OpenCV drawing).
add_library(hipode_plot STATIC plot.cpp)
target_include_directories(hipode_plot PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_include_directories(hipode_plot SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(hipode_plot PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_options(hipode_plot PRIVATE ${HIPODE_WARNINGS})
