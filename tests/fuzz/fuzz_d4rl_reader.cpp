// data::read_d4rl on HDF5 files whose structure the input decides: which keys exist, their rank,
// dimensions, element type, chunking and values (NaN and Inf included), metadata entries of any
// type, and the reader's options. The files are written with the HDF5 library, so what is fuzzed
// is our reader's checks, not HDF5's own parser (not instrumented, and known to crash on corrupt
// bytes: a corrupt file is covered by D4rlHdf5Test's truncation cases instead).
// Oracle: no crash or UB; a bad file is a DatasetError; an accepted dataset is consistent (every
// array the size its shape says, next_observations present, finite when check_finite).
#include <H5Cpp.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "data/d4rl_hdf5.hpp"
#include "fuzz_input_file.hpp"

using namespace hipode;

namespace {

// Reads the input front to back; past its end every value is 0.
class Bytes {
 public:
  Bytes(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  uint8_t byte() { return at_ < size_ ? data_[at_++] : 0; }
  uint32_t below(uint32_t n) { return n ? byte() % n : 0; }
  bool flag() { return byte() & 1; }
  double value() {
    switch (below(8)) {
      case 0: return std::nan("");
      case 1: return (byte() & 1) ? INFINITY : -INFINITY;
      case 2: return 0.0;
      default: return (int(byte()) - 128) / 16.0;
    }
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t at_ = 0;
};

const H5::PredType& element_type(uint32_t kind) {
  switch (kind) {
    case 0: return H5::PredType::IEEE_F32LE;
    case 1: return H5::PredType::IEEE_F64LE;
    case 2: return H5::PredType::STD_U8LE;
    case 3: return H5::PredType::STD_I64LE;
    default: return H5::PredType::STD_I32LE;
  }
}

// One array: usually the shape D4RL's key has (rows, or rows x cols), sometimes another rank or
// length; sometimes a string instead of numbers.
void write_array(H5::Group& where, const std::string& name, Bytes& in, hsize_t rows, hsize_t cols,
                 uint32_t usual_kind) {
  const uint32_t shape_choice = in.below(8);
  std::vector<hsize_t> dims;
  if (shape_choice == 0) {
    dims = {hsize_t(in.below(40))};                           // a vector of another length
  } else if (shape_choice == 1) {
    dims = {rows, hsize_t(in.below(5)), hsize_t(in.below(3))};  // rank 3
  } else if (shape_choice == 2) {
    dims = {hsize_t(rows + in.below(3)) - 1 + (rows == 0), cols ? cols + in.below(3) : 0};  // off by some
    if (!cols) dims.pop_back();
  } else {
    dims = cols ? std::vector<hsize_t>{rows, cols} : std::vector<hsize_t>{rows};
  }
  if (in.below(16) == 0) {  // a string where numbers belong
    H5::StrType text(H5::PredType::C_S1, 8);
    H5::DataSpace scalar(H5S_SCALAR);
    where.createDataSet(name, text, scalar).write("notnums", text);
    return;
  }
  const uint32_t kind = in.below(4) == 0 ? in.below(5) : usual_kind;
  H5::DataSpace space(int(dims.size()), dims.data());
  H5::DSetCreatPropList properties;
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total > 0 && in.flag()) {
    std::vector<hsize_t> chunk(dims);
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], 1 + in.below(16)));
    properties.setChunk(int(chunk.size()), chunk.data());
  }
  H5::DataSet set = where.createDataSet(name, element_type(kind), space, properties);
  if (total == 0) return;
  std::vector<double> values(total);
  for (double& v : values) v = kind >= 2 ? double(in.below(3)) : in.value();
  set.write(values.data(), H5::PredType::NATIVE_DOUBLE);
}

void write_file(const std::string& path, Bytes& in) {
  H5::H5File file(path, H5F_ACC_TRUNC);
  H5::Group root = file.openGroup("/");
  const hsize_t rows = in.below(24), obs = 1 + in.below(6), act = 1 + in.below(4);
  struct Key {
    const char* name;
    hsize_t cols;
    uint32_t kind;  // 0 float32, 1 float64, 2 uint8 (bool)
  };
  for (const Key& k : {Key{"observations", obs, 0}, Key{"actions", act, 0}, Key{"rewards", 0, 0},
                       Key{"terminals", 0, 2}, Key{"timeouts", 0, 2}, Key{"next_observations", obs, 0}})
    if (in.below(12) != 0) write_array(root, k.name, in, rows, k.cols, k.kind);
  if (in.flag()) {
    H5::Group infos = root.createGroup("infos");
    if (in.flag()) write_array(infos, "qpos", in, rows, 1 + in.below(4), 1);
    if (in.flag()) write_array(infos, "qvel", in, rows, 1 + in.below(4), 1);
  }
  if (in.flag()) {
    H5::Group metadata = root.createGroup("metadata");
    for (uint32_t i = 0, n = in.below(4); i < n; ++i) {
      const std::string name = "m" + std::to_string(i);
      if (in.flag()) {
        H5::Group nested = metadata.createGroup(name);
        write_array(nested, "x", in, 1 + in.below(3), 0, in.below(5));
      } else {
        write_array(metadata, name, in, 1, 0, in.below(5));
      }
    }
  }
}

void check_accepted(const data::Dataset& d, const data::ReadOptions& options) {
  d.check_consistent();  // throws std::invalid_argument (not DatasetError) if inconsistent: a finding
  const size_t n = d.size();
  if (d.observations.size() != n * d.shape.observation_dim || d.next_observations.size() != n * d.shape.observation_dim ||
      d.actions.size() != n * d.shape.action_dim || d.rewards.size() != n || d.terminals.size() != n ||
      d.timeouts.size() != n)
    __builtin_trap();
  if (options.expected_observation_dim && d.shape.observation_dim != options.expected_observation_dim) __builtin_trap();
  if (options.expected_action_dim && d.shape.action_dim != options.expected_action_dim) __builtin_trap();
  if (options.check_finite)
    for (const auto* array : {&d.observations, &d.actions, &d.rewards, &d.next_observations})
      for (float v : *array)
        if (!std::isfinite(v)) __builtin_trap();
  for (uint8_t t : d.terminals)
    if (t > 1) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  H5::Exception::dontPrint();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = fuzz_scratch_path(".hdf5");
  Bytes in(data, size);
  data::ReadOptions options;
  options.derive_missing_next_observations = in.flag();
  options.require_infos = in.below(4) == 0;
  options.check_finite = in.below(4) != 0;
  options.expected_observation_dim = in.flag() ? 1 + in.below(6) : 0;
  options.expected_action_dim = in.flag() ? 1 + in.below(4) : 0;
  try {
    write_file(path, in);
  } catch (const H5::Exception&) {
    return 0;  // a structure HDF5 itself refuses to write: nothing to read
  }
  try {
    check_accepted(data::read_d4rl(path, options), options);
  } catch (const data::DatasetError&) {
  }
  return 0;
}
