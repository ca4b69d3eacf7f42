// load_qos_yaml (the Cyclone side's QoS profiles, deploy/qos/cyclone-qos.yaml) on arbitrary text.
// Oracle: no crash or UB; a bad file is a BusError naming it, never another exception.
#include "bus/bus.hpp"
#include "bus/qos.hpp"
#include "fuzz_input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz_input_file(data, size, ".yaml");
  try {
    (void)hipode::bus::load_qos_yaml(path);
  } catch (const hipode::bus::BusError&) {
  }
  return 0;
}
