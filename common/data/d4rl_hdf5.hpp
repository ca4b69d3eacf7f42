#pragma once
// D4RL-format HDF5 files (what h5py writes for D4RL):
//   observations [N, obs] f32     actions [N, act] f32     rewards [N] f32
//   terminals [N] bool            timeouts [N] bool        next_observations [N, obs] f32
//   infos/qpos [N, nq] f64        infos/qvel [N, nv] f64   metadata/<key> scalar (string, int, float)
// gzip-compressed, chunked by rows; bools as h5py does: an int8 enum {FALSE=0, TRUE=1}.
// The reader also takes bools stored as plain (u)int8 or 0/1 floats, and any float width.

#include "data/dataset.hpp"

#include <memory>
#include <optional>
#include <string>

namespace hipode::data {

// A bad file: what() is "<file>: <detail>", e.g.
// "hopper.hdf5: key 'rewards' has 999 rows but 'observations' has 1000".
class DatasetError : public std::runtime_error {
 public:
  DatasetError(std::string file, std::string key, std::optional<std::size_t> row, const std::string& detail);
  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }  // empty when not about one key
  std::optional<std::size_t> row() const { return row_; }

 private:
  std::string file_;
  std::string key_;
  std::optional<std::size_t> row_;
};

struct WriteOptions {
  int gzip_level = 4;          // h5py's default for compression="gzip"
  std::size_t chunk_rows = 4096;  // rows per chunk (also the reader's unit for locating damage)
};

struct ReadOptions {
  // next_observations missing: true = derive them with qlearning_dataset (drops time-out rows
  // and the last row, see dataset.hpp); false = DatasetError.
  bool derive_missing_next_observations = true;
  bool require_infos = false;             // infos/qpos and infos/qvel must be present
  bool check_finite = true;               // NaN/Inf in any float array is an error
  std::size_t expected_observation_dim = 0;  // 0 = any
  std::size_t expected_action_dim = 0;       // 0 = any
};

// Writes a whole dataset (an existing file is replaced once the new one is whole). next_observations
// must be present.
void write_d4rl(const std::string& path, const Dataset& dataset, const WriteOptions& options = {});

// Reads and validates; throws DatasetError naming the file, the key and, where it applies, the row.
Dataset read_d4rl(const std::string& path, const ReadOptions& options = {});

// Appending writer for producers: episodes (or any row blocks) go to disk as they come, into
// <path>.partial; close() finishes the file and moves it to <path>. A writer destroyed without
// close() (an error on the way) removes its partial file: a file at <path> is always whole.
class D4rlWriter {
 public:
  D4rlWriter(std::string path, DatasetShape shape, WriteOptions options = {});
  ~D4rlWriter();  // abandons the file unless close() was called
  D4rlWriter(const D4rlWriter&) = delete;
  D4rlWriter& operator=(const D4rlWriter&) = delete;

  void append(const Dataset& rows);  // rows.shape must equal shape(); metadata of rows ignored
  void set_metadata(const std::string& key, const MetadataValue& value);  // written at close()
  void close();
  std::size_t rows_written() const { return rows_; }
  const DatasetShape& shape() const { return shape_; }

 private:
  struct Impl;
  std::string partial_path() const;
  void abandon();  // closes the handles, removes the partial file
  std::string path_;
  DatasetShape shape_;
  WriteOptions options_;
  std::size_t rows_ = 0;
  std::map<std::string, MetadataValue> metadata_;
  std::unique_ptr<Impl> impl_;  // the HDF5 handles; null once closed
};

}  // namespace hipode::data
