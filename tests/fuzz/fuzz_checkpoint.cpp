// CheckpointReader on arbitrary bytes, then reads of the records a learner asks for. Oracle: no
// crash or UB; a bad file is a CheckpointError (naming the file), never another failure.
#include "fuzz_input_file.hpp"
#include "nn/checkpoint.hpp"

using namespace hipode;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz_input_file(data, size, ".ckpt");
  try {
    nn::CheckpointReader reader(path);
    for (const char* name : {"total_steps", "run.step", "rng.0", "step"})
      if (reader.contains(name)) (void)reader.read_int(name);
    nn::ParamLayout layout;
    layout.add("w", 3, 2);
    layout.add("b", 3, 1);
    nn::Parameters params(layout);
    if (reader.contains("actor.values")) reader.read_parameters("actor", params);
  } catch (const nn::CheckpointError&) {
  }
  return 0;
}
