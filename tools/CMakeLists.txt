# Tools that are not pipeline stages. hipode-render: videos of task episodes (a policy's, or a
# dataset's from its stored states).
if(TARGET hipode_tasks_render)
  add_executable(hipode-render render_main.cpp)
  target_link_libraries(hipode-render PRIVATE hipode_tasks_render hipode_actors CLI11::CLI11)
  target_compile_options(hipode-render PRIVATE ${HIPODE_WARNINGS})
endif()
