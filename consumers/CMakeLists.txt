# Consumers: executables that take transitions off the bus.
add_executable(hipode-verify-stream verify_stream_main.cpp)
target_link_libraries(hipode-verify-stream PRIVATE hipode_bus hipode_runtime)
target_compile_options(hipode-verify-stream PRIVATE ${HIPODE_WARNINGS})
