# hipode_nn: small float32 network library (layers, MLP, models, Adam, checkpoints).
# hipode_learners (learners/): offline RL learners built on it.
# GCC 12 reports hundreds of false "__Y may be used uninitialized" inside avx512fintrin.h
# for every Eigen AVX-512 expression (GCC PR 105593); silence that one warning only.
set(HIPODE_NN_WARNING_EXCEPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>
    CACHE INTERNAL "warning exceptions for targets that use Eigen with AVX-512")

add_library(hipode_nn STATIC
  adam.cpp
  checkpoint.cpp
  gemm.cpp
  layers.cpp
  losses.cpp
  mlp.cpp
  models.cpp
  params.cpp
  portable_math.cpp)
target_include_directories(hipode_nn PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(hipode_nn PUBLIC Eigen3::Eigen hipode_random PRIVATE xxhash::xxhash)
target_compile_options(hipode_nn PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/learners/CMakeLists.txt)
  add_subdirectory(learners)
endif()
