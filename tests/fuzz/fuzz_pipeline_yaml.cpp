// load_pipeline on arbitrary text. Oracle: no crash or UB; a bad description is a PipelineError
// (naming the file and the key), never another exception.
#include "fuzz_input_file.hpp"
#include "pipeline.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz_input_file(data, size, ".yaml");
  try {
    hipode::launch::load_pipeline(path, {}, "/tmp/hipode-fuzz-run", "/nonexistent/bin");
  } catch (const hipode::launch::PipelineError&) {
  }
  return 0;
}
