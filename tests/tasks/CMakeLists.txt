add_executable(hipode_tasks_tests
  task_test.cpp
  episode_test.cpp
  random_policy_test.cpp)
target_link_libraries(hipode_tasks_tests PRIVATE hipode::tasks GTest::gtest_main)
target_compile_options(hipode_tasks_tests PRIVATE ${HIPODE_WARNINGS})
# Only to compare the embedded text with the checked-in files.
target_compile_definitions(hipode_tasks_tests PRIVATE
  HIPODE_TASK_MODELS_DIR="${PROJECT_SOURCE_DIR}/common/tasks/models")
gtest_discover_tests(hipode_tasks_tests DISCOVERY_TIMEOUT 60)

if(TARGET hipode_tasks_render)
  add_executable(hipode_tasks_render_tests render_test.cpp)
  target_link_libraries(hipode_tasks_render_tests PRIVATE hipode::tasks_render opencv_core opencv_imgcodecs
    opencv_videoio GTest::gtest_main)
  target_include_directories(hipode_tasks_render_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_compile_options(hipode_tasks_render_tests PRIVATE ${HIPODE_WARNINGS})
  gtest_discover_tests(hipode_tasks_render_tests DISCOVERY_TIMEOUT 60)
endif()
