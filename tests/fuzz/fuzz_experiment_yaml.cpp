// load_experiment and plan on arbitrary text. Oracle: no crash or UB; a bad description is an
// ExperimentError (naming the file and the key), never another exception.
#include "experiment.hpp"
#include "fuzz_input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz_input_file(data, size, ".yaml");
  try {
    const auto e = hipode::experiment::load_experiment(path);
    (void)hipode::experiment::plan(e, "/nonexistent/bin");
  } catch (const hipode::experiment::ExperimentError&) {
  }
  return 0;
}
