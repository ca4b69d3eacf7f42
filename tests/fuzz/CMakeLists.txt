# libFuzzer targets (clang, -fsanitize=fuzzer,address,undefined), a project of its own so the
# sanitized build compiles only the sources each target needs: deploy/fuzz.sh configures it into
# build-fuzz/, builds it and runs every target for a bounded time. Not part of the main build.
cmake_minimum_required(VERSION 3.25)
project(hipode_fuzz C CXX)  # C: FindHDF5 probes with the C compiler
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
find_package(yaml-cpp REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(spdlog REQUIRED)  # its fmt formats validate.cpp's error messages
find_path(XXHASH_INCLUDE_DIR xxhash.h REQUIRED)
find_library(XXHASH_LIBRARY xxhash REQUIRED)

set(SANITIZERS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
function(fuzz_target name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${ROOT}/common ${ROOT}/deploy/launcher ${ROOT}/experiments
                             ${XXHASH_INCLUDE_DIR})
  target_compile_options(${name} PRIVATE ${SANITIZERS} -g -O1)
  target_link_options(${name} PRIVATE ${SANITIZERS})
  target_link_libraries(${name} PRIVATE ${XXHASH_LIBRARY})
endfunction()

# Batch validation: the check every received batch goes through before it is accepted.
fuzz_target(fuzz_validate_batch fuzz_validate_batch.cpp ${ROOT}/common/bus/validate.cpp ${ROOT}/common/bus/digest.cpp)
target_link_libraries(fuzz_validate_batch PRIVATE spdlog::spdlog)
# Checkpoint files (every learner's, the augmenter's and hipode-learn's run state use this reader).
fuzz_target(fuzz_checkpoint fuzz_checkpoint.cpp ${ROOT}/common/nn/checkpoint.cpp ${ROOT}/common/nn/params.cpp)
target_link_libraries(fuzz_checkpoint PRIVATE Eigen3::Eigen)
# Pipeline descriptions (hipode-launch).
fuzz_target(fuzz_pipeline_yaml fuzz_pipeline_yaml.cpp ${ROOT}/deploy/launcher/pipeline.cpp)
target_link_libraries(fuzz_pipeline_yaml PRIVATE yaml-cpp)
# Experiment descriptions (hipode-experiment).
fuzz_target(fuzz_experiment_yaml fuzz_experiment_yaml.cpp ${ROOT}/experiments/experiment.cpp)
target_link_libraries(fuzz_experiment_yaml PRIVATE yaml-cpp nlohmann_json::nlohmann_json)
# QoS profiles (both vendors' settings are checked against this file's).
fuzz_target(fuzz_qos_yaml fuzz_qos_yaml.cpp ${ROOT}/common/bus/qos.cpp)
target_link_libraries(fuzz_qos_yaml PRIVATE yaml-cpp)
# D4RL HDF5 files (every producer, the learners' --real-file, hipode-fidelity): files of any
# structure written with the HDF5 library, read by data::read_d4rl.
find_package(HDF5 REQUIRED COMPONENTS C CXX)
fuzz_target(fuzz_d4rl_reader fuzz_d4rl_reader.cpp ${ROOT}/common/data/d4rl_hdf5.cpp ${ROOT}/common/data/dataset.cpp)
target_link_libraries(fuzz_d4rl_reader PRIVATE hdf5::hdf5_cpp hdf5::hdf5)
# The stream reader's accept path (every stage that reads a stream) on an in-memory participant.
fuzz_target(fuzz_stream_reader fuzz_stream_reader.cpp ${ROOT}/common/bus/stream.cpp ${ROOT}/common/bus/validate.cpp
            ${ROOT}/common/bus/digest.cpp ${ROOT}/common/bus/bus.cpp)
target_link_libraries(fuzz_stream_reader PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json)
# Dataset recipes (hipode-make-datasets).
fuzz_target(fuzz_recipe_yaml fuzz_recipe_yaml.cpp ${ROOT}/deploy/launcher/recipe.cpp)
target_link_libraries(fuzz_recipe_yaml PRIVATE yaml-cpp)
# hipode-dashboard: messages from foreign participants into its view, and run folders' JSON files.
fuzz_target(fuzz_dashboard fuzz_dashboard.cpp ${ROOT}/consumers/dashboard/pipeline_view.cpp
            ${ROOT}/consumers/dashboard/run_folder.cpp)
target_include_directories(fuzz_dashboard PRIVATE ${ROOT}/consumers)
target_link_libraries(fuzz_dashboard PRIVATE nlohmann_json::nlohmann_json)
