# ctest's per-test deadlines here are hang detectors, not speed checks: 300 s (the longest of these
# tests take about 30 s on a quiet machine, and 3-4 times that under stress-ng --cpu 2).
# Pipeline tests: hipode-produce, hipode-record and hipode-collect as whole processes over
# loopback DDS (domains 101..113), and hipode-send-pattern for a bad batch, plus the hipode_dataset_stream library in process;
# hipode-collect's segments (no DDS).
if(TARGET hipode_actors AND TARGET hipode_learners)
  add_executable(hipode_pipeline_test pipeline_test.cpp)
  target_link_libraries(hipode_pipeline_test PRIVATE
    hipode_dataset_stream hipode::actors hipode_learners hipode_test_support GTest::gtest_main)
  target_compile_options(hipode_pipeline_test PRIVATE ${HIPODE_WARNINGS})
  add_dependencies(hipode_pipeline_test hipode-produce hipode-record hipode-collect hipode-send-pattern)
  target_compile_definitions(hipode_pipeline_test PRIVATE HIPODE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(hipode_pipeline_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "pipeline;process" TIMEOUT ${HIPODE_TIMEOUT_300})
endif()

# The launcher's pipeline runner as a class, in process, on shell-command stages (no DDS).
add_executable(hipode_pipeline_runner_test pipeline_runner_test.cpp)
target_link_libraries(hipode_pipeline_runner_test PRIVATE hipode_launcher hipode_test_support GTest::gtest_main)
target_compile_options(hipode_pipeline_runner_test PRIVATE ${HIPODE_WARNINGS})
gtest_discover_tests(hipode_pipeline_runner_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "pipeline;launch" TIMEOUT ${HIPODE_TIMEOUT_300})

# The launcher's views without processes: the progress table redrawn in place (live_table.hpp)
# and the chart of every learner's curve (learning_curves.hpp), read back with OpenCV.
add_executable(hipode_launcher_views_test live_table_test.cpp learning_curves_test.cpp)
target_link_libraries(hipode_launcher_views_test PRIVATE hipode_launcher hipode_test_support opencv_core opencv_imgcodecs
  GTest::gtest_main)
target_include_directories(hipode_launcher_views_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_options(hipode_launcher_views_test PRIVATE ${HIPODE_WARNINGS})
gtest_discover_tests(hipode_launcher_views_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "pipeline;launch" TIMEOUT ${HIPODE_TIMEOUT_120})

# hipode-learn: mixed replay, dims check and learning curve in process; the learner as a whole
# process against producers of the other vendor, with MuJoCo evaluations (domains 160..179).
if(TARGET hipode_learn AND TARGET hipode_actors)
  add_executable(hipode_learn_test learn_test.cpp)
  target_link_libraries(hipode_learn_test PRIVATE
    hipode_learn hipode_augment_stage hipode_dataset_stream hipode_plot hipode::actors hipode_test_support opencv_core
    opencv_imgcodecs GTest::gtest_main)
  target_include_directories(hipode_learn_test PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_compile_options(hipode_learn_test PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})
  add_dependencies(hipode_learn_test hipode-learn hipode-produce hipode-send-pattern)
  gtest_discover_tests(hipode_learn_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "pipeline;process" TIMEOUT ${HIPODE_TIMEOUT_300})
endif()

# Stages as classes in one process on the in-process bus: recorder, collector (no DDS).
if(TARGET hipode_actors)
  add_executable(hipode_one_process_test one_process_test.cpp)
  target_link_libraries(hipode_one_process_test PRIVATE
    hipode_record hipode_collect hipode_dataset_stream hipode::actors hipode_test_support GTest::gtest_main)
  target_compile_options(hipode_one_process_test PRIVATE ${HIPODE_WARNINGS})
  gtest_discover_tests(hipode_one_process_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "pipeline" TIMEOUT ${HIPODE_TIMEOUT_120})
endif()

# Reproducible learners: the canonical replay in process; checkpoint and resume, swapped vendors and
# files against streams as whole processes (domains 180..183).
if(TARGET hipode_learn AND TARGET hipode_actors)
  add_executable(hipode_reproducible_learn_test reproducible_learn_test.cpp)
  target_link_libraries(hipode_reproducible_learn_test PRIVATE
    hipode_learn hipode::actors hipode_test_support GTest::gtest_main)
  target_compile_options(hipode_reproducible_learn_test PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})
  add_dependencies(hipode_reproducible_learn_test hipode-learn hipode-produce)
  gtest_discover_tests(hipode_reproducible_learn_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "pipeline;process" TIMEOUT ${HIPODE_TIMEOUT_240})
endif()

# hipode-launch on a small pipeline of produce and record (domains 190..200), and the whole
# pipeline at test size (tiny.yaml, domains 210..213).
if(TARGET hipode-launch)
  add_executable(hipode_launch_test launch_test.cpp)
  target_link_libraries(hipode_launch_test PRIVATE hipode_test_support hipode_bus hipode::data nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_options(hipode_launch_test PRIVATE ${HIPODE_WARNINGS})
  target_compile_definitions(hipode_launch_test PRIVATE HIPODE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(hipode_launch_test hipode-launch hipode-make-datasets hipode-produce hipode-record hipode-collect
    hipode-augment hipode-learn)
  gtest_discover_tests(hipode_launch_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "pipeline;process;launch" TIMEOUT ${HIPODE_TIMEOUT_300})
endif()

# hipode-critic-probe's library on a run folder written in process.
if(TARGET hipode_learn)
  add_executable(hipode_critic_probe_test critic_probe_test.cpp)
  target_link_libraries(hipode_critic_probe_test PRIVATE hipode_learn hipode_test_support GTest::gtest_main)
  target_compile_options(hipode_critic_probe_test PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})
  gtest_discover_tests(hipode_critic_probe_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "pipeline" TIMEOUT ${HIPODE_TIMEOUT_120})
endif()
