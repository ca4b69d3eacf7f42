// Versioned binary checkpoint of named parameter blocks and integers.
// Format (little-endian; full spec in common/nn/README.md):
//   "HIPODENN" | u32 version | u32 record count | records... | u64 XXH64 of all bytes before it
//   record: u32 name length | name | u32 kind
//     kind 1 (float block): u32 view count | views (u32 len, name, u32 rows, u32 cols) |
//                           u64 float count | float32 data
//     kind 2 (int64):       i64 value
// Every error (missing file, truncation, bad checksum, shape mismatch) throws
// CheckpointError naming the file and what did not match.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "nn/adam.hpp"
#include "nn/params.hpp"

namespace hipode::nn {

constexpr char kCheckpointMagic[8] = {'H', 'I', 'P', 'O', 'D', 'E', 'N', 'N'};
constexpr std::uint32_t kCheckpointVersion = 1;

class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class CheckpointWriter {
 public:
  void add_block(const std::string& name, const ParamLayout& layout, const Vector& data);
  void add_int(const std::string& name, std::int64_t value);
  // Convenience: "<name>.values", and for Adam "<name>.adam_m", ".adam_v", ".adam_step".
  void add_parameters(const std::string& name, const Parameters& params);
  void add_adam(const std::string& name, const ParamLayout& layout, const Adam& adam);
  // Writes <path>.tmp then renames, so a crash never leaves a half-written checkpoint.
  void write(const std::string& path) const;

 private:
  std::vector<char> bytes_;
  std::uint32_t records_ = 0;
};

class CheckpointReader {
 public:
  explicit CheckpointReader(const std::string& path);  // reads and verifies the whole file

  bool contains(const std::string& name) const { return records_.count(name) != 0; }
  // Throws unless the stored views equal `layout` (names, shapes, offsets).
  void read_block(const std::string& name, const ParamLayout& layout, Vector& data) const;
  std::int64_t read_int(const std::string& name) const;
  void read_parameters(const std::string& name, Parameters& params) const;
  void read_adam(const std::string& name, const ParamLayout& layout, Adam& adam) const;
  const std::string& path() const { return path_; }

 private:
  struct Record {
    std::uint32_t kind = 0;
    std::vector<TensorView> views;
    std::size_t data_offset = 0;  // byte offset of the float data or the int64 in bytes_
    std::uint64_t count = 0;      // floats in the block
  };
  const Record& find(const std::string& name, std::uint32_t kind) const;
  [[noreturn]] void fail(const std::string& what) const;

  std::string path_;
  std::vector<char> bytes_;
  std::map<std::string, Record> records_;
};

}  // namespace hipode::nn
