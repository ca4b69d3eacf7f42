# hipode_data: offline-RL datasets in memory and D4RL-format HDF5 files.
add_library(hipode_data STATIC
  src/dataset.cpp
  src/d4rl_hdf5.cpp)
add_library(hipode::data ALIAS hipode_data)
target_include_directories(hipode_data PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hipode_data PUBLIC hdf5::hdf5_cpp hdf5::hdf5)
target_compile_options(hipode_data PRIVATE ${HIPODE_WARNINGS})
set_target_properties(hipode_data PROPERTIES POSITION_INDEPENDENT_CODE ON)

# hipode_data_rollout: task episodes recorded as dataset rows (needs the tasks library).
if(TARGET hipode_tasks)
  add_library(hipode_data_rollout STATIC src/rollout.cpp)
  add_library(hipode::data_rollout ALIAS hipode_data_rollout)
  target_link_libraries(hipode_data_rollout PUBLIC hipode_data hipode_tasks)
  target_compile_options(hipode_data_rollout PRIVATE ${HIPODE_WARNINGS})
  set_target_properties(hipode_data_rollout PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

# hipode_data_policies: behaviour policies from their command-line spelling (random, actor files).
if(TARGET hipode_data_rollout AND TARGET hipode_learners)
  add_library(hipode_data_policies STATIC src/policies.cpp)
  add_library(hipode::data_policies ALIAS hipode_data_policies)
  target_link_libraries(hipode_data_policies PUBLIC hipode_data_rollout PRIVATE hipode_learners)
  target_compile_options(hipode_data_policies PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})
  set_target_properties(hipode_data_policies PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()
