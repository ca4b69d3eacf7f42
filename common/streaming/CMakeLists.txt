# hipode_dataset_stream: D4RL datasets on the bus (descriptions, episode shards, the publishing
# loop of hipode-produce, hipode-collect and hipode-augment) and the adapter between table,
# batches and replay (transition_rows.hpp).
add_library(hipode_dataset_stream STATIC dataset_stream.cpp transition_rows.cpp)
target_include_directories(hipode_dataset_stream PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(hipode_dataset_stream PUBLIC hipode_bus hipode::data hipode_learners)
target_compile_options(hipode_dataset_stream PRIVATE ${HIPODE_WARNINGS})
