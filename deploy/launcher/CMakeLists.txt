# hipode-launch: runs a pipeline description (deploy/pipelines/*.yaml), every stage its own process.
add_library(hipode_pipeline STATIC pipeline.cpp)
target_include_directories(hipode_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hipode_pipeline PUBLIC yaml-cpp)
target_compile_options(hipode_pipeline PRIVATE ${HIPODE_WARNINGS})
# The runner of a description (what hipode-launch does), a class tests run in their own process.
add_library(hipode_launcher STATIC pipeline_runner.cpp live_table.cpp learning_curves.cpp)
target_link_libraries(hipode_launcher PUBLIC hipode_pipeline nlohmann_json::nlohmann_json PRIVATE hipode_bus hipode_runtime hipode_plot)
target_compile_options(hipode_launcher PRIVATE ${HIPODE_WARNINGS})

add_executable(hipode-launch launch_main.cpp)
target_link_libraries(hipode-launch PRIVATE hipode_launcher hipode_runtime CLI11::CLI11)
target_compile_options(hipode-launch PRIVATE ${HIPODE_WARNINGS})

# hipode-make-datasets: the D4RL-style datasets of deploy/datasets/<task>.yaml, made by hipode-collect.
add_library(hipode_recipe STATIC recipe.cpp)
target_include_directories(hipode_recipe PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hipode_recipe PUBLIC yaml-cpp)
target_compile_options(hipode_recipe PRIVATE ${HIPODE_WARNINGS})
# Making them (what hipode-make-datasets does), a class.
add_library(hipode_dataset_maker STATIC dataset_maker.cpp)
target_link_libraries(hipode_dataset_maker PUBLIC hipode_recipe nlohmann_json::nlohmann_json
  PRIVATE hipode::data hipode::tasks hipode_runtime)
target_compile_options(hipode_dataset_maker PRIVATE ${HIPODE_WARNINGS})
add_executable(hipode-make-datasets make_datasets_main.cpp)
target_link_libraries(hipode-make-datasets PRIVATE hipode_build_stamp hipode_dataset_maker CLI11::CLI11)
target_compile_options(hipode-make-datasets PRIVATE ${HIPODE_WARNINGS})
add_dependencies(hipode-make-datasets hipode-collect)
target_compile_definitions(hipode-make-datasets PRIVATE HIPODE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
