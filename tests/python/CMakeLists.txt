# The Python door (common/python/hipode) against the C++ executables, as real DDS processes:
# each test its own ctest test (python3 -m unittest), label python; and deploy/experiments' Python
# scripts on folders made here (test_experiment_scripts); test_registered checks that every test is
# named here. Needs python3, python3-numpy and python3-h5py.
# Debian's python3 (where apt puts python3-numpy) before any other on the PATH (pyenv's, a venv's).
if(EXISTS /usr/bin/python3 AND NOT Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE HIPODE_NUMPY_MISSING OUTPUT_QUIET ERROR_QUIET)
endif()
if(NOT Python3_FOUND OR HIPODE_NUMPY_MISSING)
  message(WARNING "python3 with numpy not found: the Python door's tests (tests/python) are not registered")
  return()
endif()
# One ctest test per unittest test: python3 -m unittest <module>.<Class>.<test>.
function(hipode_python_test module test)
  add_test(NAME Python.${test} COMMAND ${Python3_EXECUTABLE} -m unittest -v ${module}.${test}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(Python.${test} PROPERTIES LABELS "python;process" TIMEOUT ${HIPODE_TIMEOUT_300}
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;HIPODE_BIN_DIR=${CMAKE_RUNTIME_OUTPUT_DIRECTORY};PYTHONDONTWRITEBYTECODE=1")
endfunction()
foreach(test
    Streams.test_reader_gets_every_bit_of_a_stream_from_each_vendor
    Streams.test_a_silent_loss_is_repaired_for_the_python_reader
    Streams.test_a_batch_with_a_nan_is_rejected_and_named_as_in_cpp
    Streams.test_batches_of_another_size_are_rejected
    Streams.test_a_python_writers_stream_reconciles_in_hipode_record
    Streams.test_a_python_stages_status_and_reports_reach_hipode_dashboard
    Errors.test_errors_say_what_and_where)
  hipode_python_test(test_streams ${test})
endforeach()
hipode_python_test(test_stages PythonStage.test_a_python_generators_stream_is_mixed_in_by_hipode_learn)
hipode_python_test(test_stages PythonStage.test_the_pytorch_learner_gives_the_same_scores_for_the_same_seed)
hipode_python_test(test_stages PythonStage.test_the_noise_generator_draws_from_the_rows_not_their_arrival_order)
hipode_python_test(test_stats Stats.test_welch_t_test_is_common_stats_and_checks_its_input)
hipode_python_test(test_stats CrossCheck.test_the_verdict_follows_the_welch_interval_of_the_last_evaluations)
hipode_python_test(test_stats CrossCheck.test_a_missing_or_broken_learner_run_is_named)
hipode_python_test(test_experiment_scripts CriticValues.test_the_batch_q_of_the_last_steps_is_paired_by_seed)
hipode_python_test(test_experiment_scripts CriticValues.test_the_probed_critics_are_paired_by_seed_on_the_real_rows)
hipode_python_test(test_experiment_scripts CriticValues.test_a_missing_experiment_is_named)
hipode_python_test(test_experiment_scripts
  CriticValues.test_a_probe_newer_than_its_policy_is_reused_and_a_remade_run_probed_again)
hipode_python_test(test_experiment_scripts
  EpisodeLengths.test_evaluations_lasting_the_time_limit_are_counted_overall_and_in_the_last_ones)
hipode_python_test(test_experiment_scripts
  Acceptance.test_the_states_a_file_kept_are_split_by_whether_their_transition_falls)
hipode_python_test(test_experiment_scripts PairedPower.test_the_spread_of_the_paired_differences_sets_the_power)
hipode_python_test(test_experiment_scripts PairedPower.test_missing_records_are_named)
hipode_python_test(test_experiment_scripts RecheckReport.test_a_report_agrees_with_its_records_in_every_kind_of_cell)
hipode_python_test(test_experiment_scripts RecheckReport.test_a_changed_figure_or_record_is_named)
hipode_python_test(test_experiment_scripts RecheckReport.test_an_unreadable_record_is_named)
hipode_python_test(test_experiment_scripts RecheckReport.test_the_committed_reports_agree_with_their_records)
hipode_python_test(test_registered Registered.test_every_python_test_is_registered_with_ctest)
hipode_python_test(test_bench_peer BenchPeer.test_the_tuned_steps_are_corls_math)
hipode_python_test(test_tasks Tasks.test_episodes_are_bit_identical_per_seed_and_end_by_the_tasks_rules)
hipode_python_test(test_tasks Tasks.test_scores_are_d4rls_and_evaluation_starts_where_hipode_learns_does)
