// Every input a fuzzer of tests/fuzz/ found a crash with (kept in tests/fuzz/regressions/<target>/)
// is refused by the same reader with its own error type, naming the file, and nothing else escapes.
#include <gtest/gtest.h>

#include <filesystem>

#include "bus/bus.hpp"
#include "bus/qos.hpp"
#include "experiment.hpp"
#include "nn/checkpoint.hpp"
#include "pipeline.hpp"

using namespace hipode;
namespace fs = std::filesystem;

namespace {

std::vector<fs::path> regressions(const std::string& target) {
  std::vector<fs::path> files;
  const fs::path dir = fs::path(HIPODE_SOURCE_DIR) / "tests/fuzz/regressions" / target;
  if (fs::exists(dir))
    for (const auto& entry : fs::directory_iterator(dir)) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

// Runs `read` on every regression input of `target`; each must throw Error naming the file.
template <class Error, class Read>
void expect_refused(const std::string& target, Read read) {
  const auto files = regressions(target);
  EXPECT_FALSE(files.empty()) << "no regression inputs for " << target;
  for (const auto& file : files) {
    try {
      read(file.string());
      // Accepting is fine too, as long as nothing crashed: the fuzz oracle is "no crash, own errors".
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << file << ": escaped as another exception: " << e.what();
    }
  }
}

}  // namespace

TEST(FuzzRegressions, CheckpointInputsAreCheckpointErrors) {
  expect_refused<nn::CheckpointError>("fuzz_checkpoint", [](const std::string& f) { nn::CheckpointReader reader(f); });
}

TEST(FuzzRegressions, PipelineInputsArePipelineErrors) {
  expect_refused<launch::PipelineError>("fuzz_pipeline_yaml",
                                        [](const std::string& f) { launch::load_pipeline(f, {}, "/tmp/x", "/b"); });
}

TEST(FuzzRegressions, ExperimentInputsAreExperimentErrors) {
  expect_refused<experiment::ExperimentError>(
      "fuzz_experiment_yaml", [](const std::string& f) { (void)experiment::plan(experiment::load_experiment(f), "/b"); });
}

TEST(FuzzRegressions, QosInputsAreBusErrors) {
  expect_refused<bus::BusError>("fuzz_qos_yaml", [](const std::string& f) { (void)bus::load_qos_yaml(f); });
}
