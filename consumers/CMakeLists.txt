# Consumers: executables that take transitions off the bus.
add_executable(hipode-verify-stream verify_stream_main.cpp)
target_link_libraries(hipode-verify-stream PRIVATE hipode_bus hipode_runtime)
target_compile_options(hipode-verify-stream PRIVATE ${HIPODE_WARNINGS})

# hipode-record: streams to a D4RL-format HDF5 file, with their accounting checked.
add_executable(hipode-record record_main.cpp)
target_link_libraries(hipode-record PRIVATE hipode_dataset_stream hipode_runtime)
target_compile_options(hipode-record PRIVATE ${HIPODE_WARNINGS})
