# Producers: executables that put transitions on the bus.
add_executable(hipode-send-pattern send_pattern_main.cpp)
target_link_libraries(hipode-send-pattern PRIVATE hipode_bus hipode_runtime)
target_compile_options(hipode-send-pattern PRIVATE ${HIPODE_WARNINGS})
