# Consumers: executables that take transitions off the bus.
add_executable(hipode-verify-stream verify_stream_main.cpp)
target_link_libraries(hipode-verify-stream PRIVATE hipode_bus hipode_runtime)
target_compile_options(hipode-verify-stream PRIVATE ${HIPODE_WARNINGS})

# hipode_record: hipode-record's stage as a class (record/recorder_stage.*), runnable in a test's process.
add_library(hipode_record STATIC record/recorder_stage.cpp)
target_include_directories(hipode_record PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hipode_record PUBLIC hipode_bus nlohmann_json::nlohmann_json PRIVATE hipode_dataset_stream)
target_compile_options(hipode_record PRIVATE ${HIPODE_WARNINGS})

# hipode-record: streams to a D4RL-format HDF5 file, with their accounting checked.
add_executable(hipode-record record_main.cpp)
target_link_libraries(hipode-record PRIVATE hipode_record hipode_runtime)
target_compile_options(hipode-record PRIVATE ${HIPODE_WARNINGS})

# hipode_learn: hipode-learn's parts, testable in process (mixed replay, file input, learner
# set-up, the checkpointed training run, learning curve), and the probe of a run's critic.
add_library(hipode_learn STATIC
  learn/mixed_replay.cpp
  learn/file_input.cpp
  learn/learner_setup.cpp
  learn/training_run.cpp
  learn/learning_curve.cpp
  learn/learner_stage.cpp
  learn/critic_probe.cpp)
target_include_directories(hipode_learn PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(hipode_learn PUBLIC hipode_bus hipode_learners hipode::tasks
                      PRIVATE hipode_dataset_stream hipode_plot hipode::actors hipode_stats xxhash::xxhash)
target_compile_options(hipode_learn PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})

# hipode-learn: TD3+BC / IQL / CQL on the real + synthetic streams, evaluated in the task.
add_executable(hipode-learn learn_main.cpp)
target_link_libraries(hipode-learn PRIVATE hipode_build_stamp hipode_learn hipode::tasks hipode_runtime)
target_compile_options(hipode-learn PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})

# hipode-critic-probe: how a TD3+BC run's critic values rows of datasets.
add_executable(hipode-critic-probe critic_probe_main.cpp)
target_link_libraries(hipode-critic-probe PRIVATE hipode_build_stamp hipode_learn hipode_runtime CLI11::CLI11)
target_compile_options(hipode-critic-probe PRIVATE ${HIPODE_WARNINGS})

# hipode_dashboard: hipode-dashboard's parts (the view of a pipeline, its bus readers, a finished
# run's curves, the HTTP/SSE server, the stage class) with the page built in.
set(HIPODE_DASHBOARD_PAGE
  ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/page/index.html
  ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/page/dashboard.js
  ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/page/dashboard.css)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cpp
  COMMAND ${CMAKE_COMMAND} -DPAGE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/dashboard/page
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/embed_page.cmake
  DEPENDS ${HIPODE_DASHBOARD_PAGE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/embed_page.cmake
  COMMENT "Embedding the dashboard's page")
add_library(hipode_dashboard STATIC
  dashboard/pipeline_view.cpp
  dashboard/bus_watch.cpp
  dashboard/run_folder.cpp
  dashboard/http_server.cpp
  dashboard/dashboard.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cpp)
target_include_directories(hipode_dashboard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hipode_dashboard PUBLIC hipode_bus nlohmann_json::nlohmann_json PRIVATE Boost::headers Threads::Threads)
target_compile_options(hipode_dashboard PRIVATE ${HIPODE_WARNINGS})

# hipode-dashboard: the live view in a browser (--port), or of finished runs (--run DIR).
add_executable(hipode-dashboard dashboard_main.cpp)
target_link_libraries(hipode-dashboard PRIVATE hipode_dashboard hipode_runtime)
target_compile_options(hipode-dashboard PRIVATE ${HIPODE_WARNINGS})
