# hipode-experiment: plans and the report in process; a tiny experiment as whole processes (no DDS).
add_executable(hipode_experiment_test experiment_test.cpp)
target_link_libraries(hipode_experiment_test PRIVATE hipode_experiment hipode_build_stamp hipode_test_support hipode::actors opencv_core opencv_imgcodecs
                      GTest::gtest_main)
target_include_directories(hipode_experiment_test PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_options(hipode_experiment_test PRIVATE ${HIPODE_WARNINGS})
target_compile_definitions(hipode_experiment_test PRIVATE HIPODE_EXPERIMENTS_DIR="${PROJECT_SOURCE_DIR}/deploy/experiments")
add_dependencies(hipode_experiment_test hipode-experiment hipode-make-datasets hipode-collect hipode-augment hipode-fidelity
                 hipode-learn)
gtest_discover_tests(hipode_experiment_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "experiment;process" TIMEOUT ${HIPODE_TIMEOUT_300})
