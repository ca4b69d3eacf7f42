# Tests of the augmenter: the methods in process on a system with known dynamics and value
# (augmenter_test.cpp: HIPODE; cabi_test.cpp: CABI), and hipode-augment as whole processes over DDS, domains 201..209
# (augment_process_test.cpp).
add_executable(hipode_augment_tests augmenter_test.cpp cabi_test.cpp)
target_link_libraries(hipode_augment_tests PRIVATE hipode_augment hipode::actors hipode_test_support
  GTest::gtest_main)
target_include_directories(hipode_augment_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/nn)
target_compile_options(hipode_augment_tests PRIVATE ${HIPODE_WARNINGS})
gtest_discover_tests(hipode_augment_tests TEST_PREFIX "augment." DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "augment" TIMEOUT ${HIPODE_TIMEOUT_120})

if(TARGET hipode_actors)
  add_executable(hipode_augment_process_test augment_process_test.cpp)
  target_link_libraries(hipode_augment_process_test PRIVATE hipode::actors hipode_test_support
    nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_options(hipode_augment_process_test PRIVATE ${HIPODE_WARNINGS})
  add_dependencies(hipode_augment_process_test hipode-augment hipode-produce hipode-record)
  gtest_discover_tests(hipode_augment_process_test TEST_PREFIX "augment." DISCOVERY_TIMEOUT 30
    PROPERTIES LABELS "augment;process" TIMEOUT ${HIPODE_TIMEOUT_180})
endif()

# The augmenter stage as a class, offline, in process (augmenter_stage_test.cpp).
add_executable(hipode_augment_stage_tests augmenter_stage_test.cpp)
target_link_libraries(hipode_augment_stage_tests PRIVATE hipode_augment_stage hipode::actors hipode_test_support
  GTest::gtest_main)
target_compile_options(hipode_augment_stage_tests PRIVATE ${HIPODE_WARNINGS})
gtest_discover_tests(hipode_augment_stage_tests TEST_PREFIX "augment." DISCOVERY_TIMEOUT 30
  PROPERTIES LABELS "augment" TIMEOUT ${HIPODE_TIMEOUT_120})

# Fidelity against the true simulator (fidelity_test.cpp): real transitions of every task measure
# about 0, planted errors are measured as planted; hipode-fidelity as a process (a few seconds).
add_executable(hipode_fidelity_tests fidelity_test.cpp)
target_link_libraries(hipode_fidelity_tests PRIVATE hipode_fidelity hipode::actors hipode_test_support
  GTest::gtest_main)
target_compile_options(hipode_fidelity_tests PRIVATE ${HIPODE_WARNINGS})
add_dependencies(hipode_fidelity_tests hipode-fidelity)
gtest_discover_tests(hipode_fidelity_tests TEST_PREFIX "augment." DISCOVERY_TIMEOUT 30
  PROPERTIES LABELS "augment" TIMEOUT ${HIPODE_TIMEOUT_120})

# The value check (value_check_test.cpp): a trained augmenter's V against true returns in MuJoCo,
# recomputed by hand; hipode-value-check as a process on a run folder the test writes.
add_executable(hipode_value_check_tests value_check_test.cpp)
target_link_libraries(hipode_value_check_tests PRIVATE hipode_value_check hipode_dataset_stream hipode_test_support
  GTest::gtest_main)
target_compile_options(hipode_value_check_tests PRIVATE ${HIPODE_WARNINGS})
add_dependencies(hipode_value_check_tests hipode-value-check)
gtest_discover_tests(hipode_value_check_tests TEST_PREFIX "augment." DISCOVERY_TIMEOUT 30
  PROPERTIES LABELS "augment" TIMEOUT ${HIPODE_TIMEOUT_120})
