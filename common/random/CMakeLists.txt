# hipode_random: the one pseudo-random generator (header only), below nn and tasks.
add_library(hipode_random INTERFACE)
target_include_directories(hipode_random INTERFACE ${PROJECT_SOURCE_DIR}/common)
