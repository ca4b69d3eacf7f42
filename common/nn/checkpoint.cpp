#include "nn/checkpoint.hpp"

#include <xxhash.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

namespace hipode::nn {

namespace {

constexpr std::uint32_t kKindBlock = 1;
constexpr std::uint32_t kKindInt = 2;
constexpr std::size_t kHeaderBytes = sizeof(kCheckpointMagic) + 4 + 4;

template <typename T>
void put(std::vector<char>& out, const T& value) {
  const char* p = reinterpret_cast<const char*>(&value);
  out.insert(out.end(), p, p + sizeof(T));
}

void put_string(std::vector<char>& out, const std::string& s) {
  put(out, static_cast<std::uint32_t>(s.size()));
  out.insert(out.end(), s.begin(), s.end());
}

std::string shape(int rows, int cols) { return std::to_string(rows) + "x" + std::to_string(cols); }

// Bounds-checked cursor over the file bytes; `fail` reports truncation with the file name.
struct Cursor {
  const std::vector<char>& bytes;
  std::size_t pos;
  std::size_t end;
  const std::string& path;

  void need(std::size_t n, const char* what) const {
    if (end - pos < n)
      throw CheckpointError("checkpoint " + path + ": truncated while reading " + what + " at byte " +
                            std::to_string(pos) + " (file has " + std::to_string(bytes.size()) + " bytes)");
  }
  template <typename T>
  T get(const char* what) {
    need(sizeof(T), what);
    T value;
    std::memcpy(&value, bytes.data() + pos, sizeof(T));
    pos += sizeof(T);
    return value;
  }
  std::string get_string(const char* what) {
    const auto n = get<std::uint32_t>(what);
    need(n, what);
    std::string s(bytes.data() + pos, n);
    pos += n;
    return s;
  }
};

}  // namespace

void CheckpointWriter::add_block(const std::string& name, const ParamLayout& layout, const Vector& data) {
  if (static_cast<std::size_t>(data.size()) != layout.size())
    throw std::invalid_argument("CheckpointWriter: block " + name + " size differs from its layout");
  put_string(bytes_, name);
  put(bytes_, kKindBlock);
  put(bytes_, static_cast<std::uint32_t>(layout.views().size()));
  for (const TensorView& v : layout.views()) {
    put_string(bytes_, v.name);
    put(bytes_, static_cast<std::uint32_t>(v.rows));
    put(bytes_, static_cast<std::uint32_t>(v.cols));
  }
  put(bytes_, static_cast<std::uint64_t>(data.size()));
  const char* p = reinterpret_cast<const char*>(data.data());
  bytes_.insert(bytes_.end(), p, p + data.size() * sizeof(float));
  ++records_;
}

void CheckpointWriter::add_int(const std::string& name, std::int64_t value) {
  put_string(bytes_, name);
  put(bytes_, kKindInt);
  put(bytes_, value);
  ++records_;
}

void CheckpointWriter::add_parameters(const std::string& name, const Parameters& params) {
  add_block(name + ".values", params.layout(), params.values());
}

void CheckpointWriter::add_adam(const std::string& name, const ParamLayout& layout, const Adam& adam) {
  add_block(name + ".adam_m", layout, adam.state().m);
  add_block(name + ".adam_v", layout, adam.state().v);
  add_int(name + ".adam_step", adam.state().step);
}

void CheckpointWriter::write(const std::string& path) const {
  std::vector<char> file;
  file.reserve(kHeaderBytes + bytes_.size() + 8);
  file.insert(file.end(), std::begin(kCheckpointMagic), std::end(kCheckpointMagic));
  put(file, kCheckpointVersion);
  put(file, records_);
  file.insert(file.end(), bytes_.begin(), bytes_.end());
  put(file, static_cast<std::uint64_t>(XXH64(file.data(), file.size(), 0)));

  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw CheckpointError("checkpoint " + path + ": cannot open " + tmp + " for writing");
    out.write(file.data(), static_cast<std::streamsize>(file.size()));
    if (!out) throw CheckpointError("checkpoint " + path + ": write failed (disk full?)");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw CheckpointError("checkpoint " + path + ": cannot rename " + tmp + " into place");
}

CheckpointReader::CheckpointReader(const std::string& path) : path_(path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("cannot open file (does it exist?)");
  bytes_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (bytes_.size() < kHeaderBytes + 8 || std::memcmp(bytes_.data(), kCheckpointMagic, 8) != 0) {
    if (bytes_.size() >= 8 && std::memcmp(bytes_.data(), kCheckpointMagic, 8) == 0)
      fail("truncated: only " + std::to_string(bytes_.size()) + " bytes");
    fail("not a hipode checkpoint (bad magic; expected \"HIPODENN\")");
  }
  Cursor cursor{bytes_, 8, bytes_.size() - 8, path_};
  const auto version = cursor.get<std::uint32_t>("version");
  if (version != kCheckpointVersion)
    fail("format version " + std::to_string(version) + ", this build reads version " +
         std::to_string(kCheckpointVersion));
  const auto count = cursor.get<std::uint32_t>("record count");
  // Parse the records first so a truncated file reports truncation, not a checksum error.
  for (std::uint32_t r = 0; r < count; ++r) {
    std::string name = cursor.get_string("record name");
    Record record;
    record.kind = cursor.get<std::uint32_t>("record kind");
    if (record.kind == kKindBlock) {
      const auto n_views = cursor.get<std::uint32_t>("view count");
      ParamLayout layout;
      for (std::uint32_t v = 0; v < n_views; ++v) {
        std::string view_name = cursor.get_string("view name");
        const auto rows = cursor.get<std::uint32_t>("view rows");
        const auto cols = cursor.get<std::uint32_t>("view cols");
        // Sizes a network can have; anything else is damage (and would overflow the layout's ints).
        constexpr std::uint32_t kMaxSide = 1u << 20;
        if (rows == 0 || cols == 0 || rows > kMaxSide || cols > kMaxSide || std::uint64_t(rows) * cols > (1ull << 31))
          fail("record " + name + " view '" + view_name + "' has an impossible shape " + std::to_string(rows) + " x " +
               std::to_string(cols));
        if (layout.find(view_name) >= 0) fail("record " + name + " names view '" + view_name + "' twice");
        layout.add(view_name, static_cast<int>(rows), static_cast<int>(cols));
      }
      record.views = layout.views();
      record.count = cursor.get<std::uint64_t>("float count");
      if (record.count != layout.size())
        fail("record " + name + " holds " + std::to_string(record.count) + " floats but its views need " +
             std::to_string(layout.size()));
      if (record.count > bytes_.size() / sizeof(float))  // before multiplying: no overflow past the check below
        fail("truncated: record " + name + " claims " + std::to_string(record.count) + " floats");
      cursor.need(record.count * sizeof(float), ("data of " + name).c_str());
      record.data_offset = cursor.pos;
      cursor.pos += record.count * sizeof(float);
    } else if (record.kind == kKindInt) {
      record.data_offset = cursor.pos;
      cursor.get<std::int64_t>("integer");
    } else {
      fail("record " + name + " has unknown kind " + std::to_string(record.kind));
    }
    records_[name] = std::move(record);
  }
  if (cursor.pos != cursor.end) fail("trailing bytes after the last record (corrupt or truncated)");
  std::uint64_t stored;
  std::memcpy(&stored, bytes_.data() + bytes_.size() - 8, 8);
  if (stored != XXH64(bytes_.data(), bytes_.size() - 8, 0)) fail("checksum mismatch: the file is corrupt");
}

const CheckpointReader::Record& CheckpointReader::find(const std::string& name, std::uint32_t kind) const {
  auto it = records_.find(name);
  if (it == records_.end()) fail("has no record named " + name);
  if (it->second.kind != kind) fail("record " + name + " has the wrong kind");
  return it->second;
}

void CheckpointReader::read_block(const std::string& name, const ParamLayout& layout, Vector& data) const {
  const Record& record = find(name, kKindBlock);
  const auto& expected = layout.views();
  if (record.views.size() != expected.size())
    fail("record " + name + " has " + std::to_string(record.views.size()) + " tensors, expected " +
         std::to_string(expected.size()) + " [" + layout.describe() + "]");
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const TensorView& got = record.views[i];
    const TensorView& want = expected[i];
    if (got.name != want.name || got.rows != want.rows || got.cols != want.cols)
      fail("record " + name + " tensor " + std::to_string(i) + " is " + got.name + " " + shape(got.rows, got.cols) +
           ", expected " + want.name + " " + shape(want.rows, want.cols));
  }
  data.resize(static_cast<Eigen::Index>(record.count));
  std::memcpy(data.data(), bytes_.data() + record.data_offset, record.count * sizeof(float));
}

std::int64_t CheckpointReader::read_int(const std::string& name) const {
  const Record& record = find(name, kKindInt);
  std::int64_t value;
  std::memcpy(&value, bytes_.data() + record.data_offset, sizeof(value));
  return value;
}

void CheckpointReader::read_parameters(const std::string& name, Parameters& params) const {
  read_block(name + ".values", params.layout(), params.values());
}

void CheckpointReader::read_adam(const std::string& name, const ParamLayout& layout, Adam& adam) const {
  read_block(name + ".adam_m", layout, adam.state().m);
  read_block(name + ".adam_v", layout, adam.state().v);
  adam.state().step = read_int(name + ".adam_step");
}

void CheckpointReader::fail(const std::string& what) const {
  throw CheckpointError("checkpoint " + path_ + ": " + what);
}

}  // namespace hipode::nn
