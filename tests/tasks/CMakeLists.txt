add_executable(hipode_tasks_tests
  task_test.cpp
  episode_test.cpp
  random_policy_test.cpp)
target_link_libraries(hipode_tasks_tests PRIVATE hipode::tasks GTest::gtest_main)
target_compile_options(hipode_tasks_tests PRIVATE ${HIPODE_WARNINGS})
# Only to compare the embedded text with the checked-in files.
target_compile_definitions(hipode_tasks_tests PRIVATE
  HIPODE_TASK_MODELS_DIR="${PROJECT_SOURCE_DIR}/common/tasks/models")
gtest_discover_tests(hipode_tasks_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS tasks)

# Under AddressSanitizer (deploy/test.sh --sanitize) rendering's leaks go unchecked: they lie in a
# system library unloaded before the exit-time check (Mesa's EGL driver or a video codec), which
# LeakSanitizer can only call "<unknown module>", so no suppression can name it.
set(HIPODE_RENDER_TEST_ENV "")
if(HIPODE_SANITIZE MATCHES "address")
  set(HIPODE_RENDER_TEST_ENV ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::detect_leaks=0")
endif()

if(TARGET hipode_tasks_render)
  add_executable(hipode_tasks_render_tests render_test.cpp)
  target_link_libraries(hipode_tasks_render_tests PRIVATE hipode::tasks_render opencv_core opencv_imgcodecs
    opencv_videoio GTest::gtest_main)
  target_include_directories(hipode_tasks_render_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_compile_options(hipode_tasks_render_tests PRIVATE ${HIPODE_WARNINGS})
  gtest_discover_tests(hipode_tasks_render_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS tasks ${HIPODE_RENDER_TEST_ENV})
endif()

# hipode-render rolls a committed behaviour actor and renders its episode, one frame per step.
if(TARGET hipode-render)
  add_test(NAME RenderCommand.PolicyEpisodeToMp4
    COMMAND hipode-render --task hopper --policy actor:${PROJECT_SOURCE_DIR}/deploy/behaviour/hopper/actor-s00280000.ckpt
            --steps 60 --width 160 --height 120 -o ${CMAKE_CURRENT_BINARY_DIR}/render-policy-episode.mp4)
  set_tests_properties(RenderCommand.PolicyEpisodeToMp4 PROPERTIES
    PASS_REGULAR_EXPRESSION "episode of 60 steps, return [0-9.]+.*render-policy-episode.mp4: 60 frames"
    SKIP_REGULAR_EXPRESSION "EGL:" LABELS tasks TIMEOUT ${HIPODE_TIMEOUT_120} ${HIPODE_RENDER_TEST_ENV})
endif()
