# hipode_tasks: Hopper, HalfCheetah, Walker2d with Gymnasium v4 semantics over MuJoCo.
# The MJCF files in models/ are compiled into the library (generated embedded_models.cpp).

set(HIPODE_TASK_MODELS
  ${CMAKE_CURRENT_SOURCE_DIR}/models/hopper.xml
  ${CMAKE_CURRENT_SOURCE_DIR}/models/halfcheetah.xml
  ${CMAKE_CURRENT_SOURCE_DIR}/models/walker2d.xml)
set(HIPODE_EMBEDDED_MODELS ${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_models.cpp)
add_custom_command(
  OUTPUT ${HIPODE_EMBEDDED_MODELS}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND ${CMAKE_COMMAND} "-DOUTPUT=${HIPODE_EMBEDDED_MODELS}" "-DMODELS=${HIPODE_TASK_MODELS}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_models.cmake
  DEPENDS ${HIPODE_TASK_MODELS} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_models.cmake
  COMMENT "Embedding task models"
  VERBATIM)

add_library(hipode_tasks STATIC
  rng.cpp
  task_facts.cpp
  task.cpp
  ${HIPODE_EMBEDDED_MODELS})
add_library(hipode::tasks ALIAS hipode_tasks)
target_include_directories(hipode_tasks PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(hipode_tasks PUBLIC mujoco::mujoco hipode_random)
target_compile_options(hipode_tasks PRIVATE ${HIPODE_WARNINGS})
set_target_properties(hipode_tasks PROPERTIES POSITION_INDEPENDENT_CODE ON)

# hipode_tasks_render: offscreen video of episodes (EGL surfaceless + MuJoCo renderer + OpenCV).
find_package(OpenGL COMPONENTS OpenGL EGL)
if(OpenGL_EGL_FOUND)
  add_library(hipode_tasks_render STATIC render.cpp)
  add_library(hipode::tasks_render ALIAS hipode_tasks_render)
  target_link_libraries(hipode_tasks_render
    PUBLIC hipode_tasks
    PRIVATE OpenGL::EGL OpenGL::OpenGL opencv_core opencv_imgproc opencv_videoio)
  target_include_directories(hipode_tasks_render PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_compile_options(hipode_tasks_render PRIVATE ${HIPODE_WARNINGS})
else()
  message(STATUS "EGL not found (libegl-dev): hipode_tasks_render and hipode-render are not built")
endif()
