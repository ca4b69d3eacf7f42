// Per-row provenance beside a D4RL file's arrays: where each row came from, as hipode-record and
// hipode-augment store it. Kept apart from the D4RL layout (d4rl_hdf5.hpp) because D4RL has no
// such keys; readers of plain D4RL files never need it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hipode::data {

// Per-row provenance the recorder stores beside the D4RL arrays, under infos/:
//   infos/origin [N] int8 (0 real, 1 synthetic), infos/episode_id [N] int64,
//   infos/step_id [N] int32, infos/writer [N] int32 (index i of metadata "writers/<i>/name").
struct RowProvenance {
  std::vector<int8_t> origin;
  std::vector<int64_t> episode_id;
  std::vector<int32_t> step_id;
  std::vector<int32_t> writer;
  size_t size() const { return origin.size(); }
};
// Adds the arrays to an existing, closed HDF5 file. Throws data::DatasetError.
void write_row_provenance(const std::string& path, const RowProvenance& provenance);
// Reads them back; throws data::DatasetError naming the missing key.
RowProvenance read_row_provenance(const std::string& path);

}  // namespace hipode::data
