# hipode_stats: summaries, t tests, Holm's correction and rliable's bootstrap aggregates (nn::Rng, header-only, for
# the bootstraps).
add_library(hipode_stats STATIC statistics.cpp)
target_include_directories(hipode_stats PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(hipode_stats PRIVATE Eigen3::Eigen)
target_compile_options(hipode_stats PRIVATE ${HIPODE_WARNINGS})
set_target_properties(hipode_stats PROPERTIES POSITION_INDEPENDENT_CODE ON)  # in libhipode_capi.so too
