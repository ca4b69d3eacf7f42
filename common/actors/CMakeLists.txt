# hipode_actors: what acts in a task, above data, tasks and the learners: task episodes recorded as
# dataset rows (rollout) and behaviour policies from their command-line spelling (policies).
if(TARGET hipode_tasks AND TARGET hipode_learners)
  add_library(hipode_actors STATIC rollout.cpp policies.cpp)
  add_library(hipode::actors ALIAS hipode_actors)
  target_link_libraries(hipode_actors PUBLIC hipode_data hipode_tasks PRIVATE hipode_learners)
  target_compile_options(hipode_actors PRIVATE ${HIPODE_WARNINGS} ${HIPODE_NN_WARNING_EXCEPTIONS})
  set_target_properties(hipode_actors PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()
