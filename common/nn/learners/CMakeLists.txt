# hipode_learners: offline RL learners (TD3+BC, IQL, CQL) on hipode_nn; one file each,
# shared pieces (dataset, batches, normalization, the Learner interface) once.
add_library(hipode_learners STATIC
  cql.cpp
  environment.cpp
  iql.cpp
  replay.cpp
  sac.cpp
  td3_bc.cpp)
target_link_libraries(hipode_learners PUBLIC hipode_nn)
target_compile_options(hipode_learners PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})
