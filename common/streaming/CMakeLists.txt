# hipode_dataset_stream: D4RL datasets on the bus (rows <-> batches, descriptions, episode
# shards, the publishing loop of hipode-produce and hipode-collect).
add_library(hipode_dataset_stream STATIC dataset_stream.cpp)
target_include_directories(hipode_dataset_stream PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(hipode_dataset_stream PUBLIC hipode_bus hipode::data)
target_compile_options(hipode_dataset_stream PRIVATE ${HIPODE_WARNINGS})
