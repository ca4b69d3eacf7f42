# hipode_nn: small float32 network library (layers, MLP, models, Adam, checkpoints).
# hipode_learners (learners/): offline RL learners built on it.
add_library(hipode_nn STATIC
  adam.cpp
  checkpoint.cpp
  gemm.cpp
  layers.cpp
  losses.cpp
  malloc_tuning.cpp
  mlp.cpp
  models.cpp
  params.cpp)
target_include_directories(hipode_nn PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(hipode_nn PUBLIC Eigen3::Eigen PRIVATE xxhash::xxhash)
target_compile_options(hipode_nn PRIVATE ${HIPODE_WARNINGS})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/learners/CMakeLists.txt)
  add_subdirectory(learners)
endif()
