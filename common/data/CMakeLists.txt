# hipode_data: offline-RL datasets in memory and D4RL-format HDF5 files (the only HDF5 code).
add_library(hipode_data STATIC
  dataset.cpp
  d4rl_hdf5.cpp
  row_provenance.cpp)
add_library(hipode::data ALIAS hipode_data)
target_include_directories(hipode_data PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(hipode_data PUBLIC hdf5::hdf5_cpp hdf5::hdf5)
target_compile_options(hipode_data PRIVATE ${HIPODE_WARNINGS})
set_target_properties(hipode_data PROPERTIES POSITION_INDEPENDENT_CODE ON)
