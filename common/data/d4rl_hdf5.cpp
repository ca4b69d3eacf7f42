#include "data/d4rl_hdf5.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cmath>
#include <sstream>

namespace hipode::data {

DatasetError::DatasetError(std::string file, std::string key, std::optional<std::size_t> row,
                           const std::string& detail)
    : std::runtime_error(file + ": " + detail), file_(std::move(file)), key_(std::move(key)), row_(row) {}

namespace {

// ---------------------------------------------------------------------------------------------
// HDF5 helpers

// HDF5's own messages for the last failure ("truncated file: eof = ...", "inflate() failed"), which
// say more than the C++ exception's "H5Fopen failed". The C++ wrapper may clear the error stack
// before it throws, so the stack is captured by an automatic error handler when the call fails.
thread_local std::string last_hdf5_error;

herr_t capture_hdf5_error(hid_t stack, void*) {
  if (!last_hdf5_error.empty()) return 0;  // keep the first, innermost failure
  std::string text;
  H5Ewalk2(
      stack, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* err, void* data) -> herr_t {
        auto* out = static_cast<std::string*>(data);
        if (n < 3 && err->desc && *err->desc) {
          if (!out->empty()) *out += "; ";
          *out += err->desc;
        }
        return 0;
      },
      &text);
  last_hdf5_error = text;
  return 0;
}

// Replaces HDF5's printing to stderr with the capture above.
void install_hdf5_error_capture() {
  H5Eset_auto2(H5E_DEFAULT, capture_hdf5_error, nullptr);
  last_hdf5_error.clear();
}

std::string hdf5_error_detail(const H5::Exception& e) {
  std::string text = last_hdf5_error.empty() ? e.getDetailMsg() : last_hdf5_error;
  last_hdf5_error.clear();
  return text;
}

bool link_exists(const H5::H5Location& where, const std::string& key) {
  // H5Lexists wants every intermediate group to exist: check the path one level at a time.
  std::string prefix;
  std::stringstream parts(key);
  std::string part;
  while (std::getline(parts, part, '/')) {
    prefix += (prefix.empty() ? "" : "/") + part;
    if (H5Lexists(where.getId(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
  }
  return true;
}

H5::EnumType make_bool_type() {
  // h5py's numpy.bool_: enum over int8 with FALSE=0, TRUE=1.
  H5::EnumType type(H5::PredType::NATIVE_INT8);
  std::int8_t value = 0;
  type.insert("FALSE", &value);
  value = 1;
  type.insert("TRUE", &value);
  return type;
}

// Objects are created without modification times, so the same data makes the same bytes (an
// experiment checks a remade synthetic file against its record's digest).
H5::Group create_group(H5::Group& parent, const std::string& name) {
  const hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
  H5Pset_obj_track_times(gcpl, false);
  const hid_t id = H5Gcreate2(parent.getId(), name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT);
  H5Pclose(gcpl);
  if (id < 0) throw H5::GroupIException("create_group", "cannot create group " + name);
  H5::Group group(id);
  H5Gclose(id);  // the C++ object holds its own reference
  return group;
}

H5::DSetCreatPropList untimed_dataset_properties() {
  H5::DSetCreatPropList plist;
  H5Pset_obj_track_times(plist.getId(), false);
  return plist;
}

H5::Group open_or_create_group(H5::Group parent, const std::string& name) {
  if (H5Lexists(parent.getId(), name.c_str(), H5P_DEFAULT) > 0) return parent.openGroup(name);
  return create_group(parent, name);
}

// ---------------------------------------------------------------------------------------------
// Writing

H5::DataSet create_rows(H5::Group& where, const std::string& name, const H5::DataType& file_type,
                        std::size_t columns, const WriteOptions& options) {
  const int rank = columns == 0 ? 1 : 2;
  const hsize_t dims[2] = {0, columns};
  const hsize_t max_dims[2] = {H5S_UNLIMITED, columns};
  const hsize_t chunk[2] = {std::max<hsize_t>(1, options.chunk_rows), std::max<hsize_t>(1, columns)};
  H5::DSetCreatPropList plist = untimed_dataset_properties();
  plist.setChunk(rank, chunk);
  if (options.gzip_level > 0) plist.setDeflate(options.gzip_level);
  return where.createDataSet(name, file_type, H5::DataSpace(rank, dims, max_dims), plist);
}

void append_rows(H5::DataSet& dataset, const void* data, const H5::DataType& memory_type, std::size_t old_rows,
                 std::size_t new_rows, std::size_t columns) {
  if (new_rows == 0) return;
  const int rank = columns == 0 ? 1 : 2;
  const hsize_t size[2] = {old_rows + new_rows, columns};
  dataset.extend(size);
  H5::DataSpace file_space = dataset.getSpace();
  const hsize_t offset[2] = {old_rows, 0};
  const hsize_t count[2] = {new_rows, columns};
  file_space.selectHyperslab(H5S_SELECT_SET, count, offset);
  H5::DataSpace memory_space(rank, count);
  dataset.write(data, memory_type, memory_space, file_space);
}

void write_metadata_value(H5::Group& group, const std::string& name, const MetadataValue& value) {
  const H5::DataSpace scalar(H5S_SCALAR);
  if (const auto* s = std::get_if<std::string>(&value)) {
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    type.setCset(H5T_CSET_UTF8);
    group.createDataSet(name, type, scalar, untimed_dataset_properties()).write(*s, type);
  } else if (const auto* i = std::get_if<std::int64_t>(&value)) {
    group.createDataSet(name, H5::PredType::STD_I64LE, scalar, untimed_dataset_properties())
        .write(i, H5::PredType::NATIVE_INT64);
  } else {
    const double d = std::get<double>(value);
    group.createDataSet(name, H5::PredType::IEEE_F64LE, scalar, untimed_dataset_properties())
        .write(&d, H5::PredType::NATIVE_DOUBLE);
  }
}

}  // namespace

struct D4rlWriter::Impl {
  H5::H5File file;
  H5::EnumType bool_type = make_bool_type();
  H5::DataSet observations, actions, rewards, terminals, timeouts, next_observations, qpos, qvel;
};

D4rlWriter::D4rlWriter(std::string path, DatasetShape shape, WriteOptions options)
    : path_(std::move(path)), shape_(shape), options_(options) {
  install_hdf5_error_capture();
  try {
    impl_ = std::make_unique<Impl>();
    impl_->file = H5::H5File(partial_path(), H5F_ACC_TRUNC);
    H5::Group root = impl_->file.openGroup("/");
    auto& i = *impl_;
    i.observations = create_rows(root, "observations", H5::PredType::IEEE_F32LE, shape_.observation_dim, options_);
    i.actions = create_rows(root, "actions", H5::PredType::IEEE_F32LE, shape_.action_dim, options_);
    i.rewards = create_rows(root, "rewards", H5::PredType::IEEE_F32LE, 0, options_);
    i.terminals = create_rows(root, "terminals", i.bool_type, 0, options_);
    i.timeouts = create_rows(root, "timeouts", i.bool_type, 0, options_);
    i.next_observations =
        create_rows(root, "next_observations", H5::PredType::IEEE_F32LE, shape_.observation_dim, options_);
    if (shape_.qpos_dim || shape_.qvel_dim) {
      H5::Group infos = create_group(root, "infos");
      if (shape_.qpos_dim) i.qpos = create_rows(infos, "qpos", H5::PredType::IEEE_F64LE, shape_.qpos_dim, options_);
      if (shape_.qvel_dim) i.qvel = create_rows(infos, "qvel", H5::PredType::IEEE_F64LE, shape_.qvel_dim, options_);
    }
  } catch (const H5::Exception& e) {
    abandon();
    throw DatasetError(path_, "", std::nullopt, "cannot create the file: " + hdf5_error_detail(e));
  }
}

D4rlWriter::~D4rlWriter() { abandon(); }

std::string D4rlWriter::partial_path() const { return path_ + ".partial"; }

void D4rlWriter::abandon() {
  if (!impl_) return;
  try {
    impl_->file.close();
  } catch (...) {
    // The file is removed anyway.
  }
  impl_.reset();
  std::remove(partial_path().c_str());
}

void D4rlWriter::append(const Dataset& rows) {
  if (!impl_) throw std::logic_error(path_ + ": append() after close()");
  if (!(rows.shape == shape_)) throw std::invalid_argument(path_ + ": appended rows have another shape");
  rows.check_consistent();
  const std::size_t n = rows.size();
  auto& i = *impl_;
  try {
    append_rows(i.observations, rows.observations.data(), H5::PredType::NATIVE_FLOAT, rows_, n, shape_.observation_dim);
    append_rows(i.actions, rows.actions.data(), H5::PredType::NATIVE_FLOAT, rows_, n, shape_.action_dim);
    append_rows(i.rewards, rows.rewards.data(), H5::PredType::NATIVE_FLOAT, rows_, n, 0);
    append_rows(i.terminals, rows.terminals.data(), i.bool_type, rows_, n, 0);
    append_rows(i.timeouts, rows.timeouts.data(), i.bool_type, rows_, n, 0);
    append_rows(i.next_observations, rows.next_observations.data(), H5::PredType::NATIVE_FLOAT, rows_, n,
                shape_.observation_dim);
    if (shape_.qpos_dim) append_rows(i.qpos, rows.qpos.data(), H5::PredType::NATIVE_DOUBLE, rows_, n, shape_.qpos_dim);
    if (shape_.qvel_dim) append_rows(i.qvel, rows.qvel.data(), H5::PredType::NATIVE_DOUBLE, rows_, n, shape_.qvel_dim);
  } catch (const H5::Exception& e) {
    throw DatasetError(path_, "", rows_, "cannot append rows " + std::to_string(rows_) + ".." +
                                             std::to_string(rows_ + n) + ": " + hdf5_error_detail(e));
  }
  rows_ += n;
}

void D4rlWriter::set_metadata(const std::string& key, const MetadataValue& value) {
  if (key.empty() || key.front() == '/' || key.back() == '/')
    throw std::invalid_argument("metadata key '" + key + "' must be a relative name such as 'algorithm'");
  metadata_[key] = value;
}

void D4rlWriter::close() {
  if (!impl_) return;
  try {
    if (!metadata_.empty()) {
      H5::Group root = impl_->file.openGroup("/");
      H5::Group group = create_group(root, "metadata");
      for (const auto& [key, value] : metadata_) {
        // "policy/name" -> group policy, dataset name.
        H5::Group where = group;
        std::string name = key;
        for (std::size_t slash; (slash = name.find('/')) != std::string::npos;) {
          where = open_or_create_group(where, name.substr(0, slash));
          name = name.substr(slash + 1);
        }
        write_metadata_value(where, name, value);
      }
    }
    impl_->file.close();
  } catch (const H5::Exception& e) {
    abandon();
    throw DatasetError(path_, "metadata", std::nullopt, "cannot finish the file: " + hdf5_error_detail(e));
  }
  impl_.reset();
  if (std::rename(partial_path().c_str(), path_.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(partial_path().c_str());
    throw DatasetError(path_, "", std::nullopt, "cannot move the finished " + partial_path() + " into place: " + why);
  }
}

void write_d4rl(const std::string& path, const Dataset& dataset, const WriteOptions& options) {
  D4rlWriter writer(path, dataset.shape, options);
  writer.append(dataset);
  for (const auto& [key, value] : dataset.metadata) writer.set_metadata(key, value);
  writer.close();
}

// ---------------------------------------------------------------------------------------------
// Reading

namespace {

struct ArrayInfo {
  std::string key;
  H5::DataSet dataset;
  std::vector<hsize_t> dims;  // (rank)
  H5T_class_t type_class = H5T_NO_CLASS;
  std::size_t type_size = 0;
  hsize_t block_rows = 0;  // rows read at once: the chunk height when chunked
};

const char* class_name(H5T_class_t c) {
  switch (c) {
    case H5T_INTEGER: return "integer";
    case H5T_FLOAT: return "float";
    case H5T_STRING: return "string";
    case H5T_ENUM: return "enum";
    case H5T_COMPOUND: return "compound";
    default: return "non-numeric";
  }
}

std::string dims_text(const std::vector<hsize_t>& dims) {
  std::string text = "[";
  for (std::size_t i = 0; i < dims.size(); ++i) text += (i ? ", " : "") + std::to_string(dims[i]);
  return text + "]";
}

class FileReader {
 public:
  FileReader(std::string path, const ReadOptions& options) : path_(std::move(path)), options_(options) {
    install_hdf5_error_capture();
    try {
      file_ = H5::H5File(path_, H5F_ACC_RDONLY);
    } catch (const H5::Exception& e) {
      throw DatasetError(path_, "", std::nullopt,
                         "cannot open as HDF5: " + hdf5_error_detail(e));
    }
  }

  bool has(const std::string& key) const { return link_exists(file_, key); }

  // rank 1: [N]; rank 2: [N, columns].
  ArrayInfo open(const std::string& key, int rank) const {
    if (!has(key)) throw error(key, std::nullopt, "missing key '" + key + "'");
    ArrayInfo info;
    info.key = key;
    try {
      info.dataset = file_.openDataSet(key);
      H5::DataSpace space = info.dataset.getSpace();
      info.dims.resize(static_cast<std::size_t>(space.getSimpleExtentNdims()));
      space.getSimpleExtentDims(info.dims.data());
      info.type_class = info.dataset.getTypeClass();
      info.type_size = info.dataset.getDataType().getSize();
      H5::DSetCreatPropList plist = info.dataset.getCreatePlist();
      info.block_rows = 65536;
      if (plist.getLayout() == H5D_CHUNKED) {
        std::vector<hsize_t> chunk(info.dims.size());
        plist.getChunk(static_cast<int>(chunk.size()), chunk.data());
        if (!chunk.empty()) info.block_rows = std::max<hsize_t>(1, chunk[0]);
      }
    } catch (const H5::Exception& e) {
      throw error(key, std::nullopt, "key '" + key + "' cannot be opened as a dataset: " + hdf5_error_detail(e));
    }
    if (static_cast<int>(info.dims.size()) != rank)
      throw error(key, std::nullopt,
                  "key '" + key + "' has rank " + std::to_string(info.dims.size()) + " " + dims_text(info.dims) +
                      ", expected rank " + std::to_string(rank) + (rank == 1 ? " [N]" : " [N, columns]"));
    return info;
  }

  void expect_rows(const ArrayInfo& info, const ArrayInfo& reference) const {
    if (info.dims[0] != reference.dims[0])
      throw error(info.key, std::nullopt,
                  "key '" + info.key + "' has " + std::to_string(info.dims[0]) + " rows but '" + reference.key +
                      "' has " + std::to_string(reference.dims[0]));
  }

  void expect_float(const ArrayInfo& info) const {
    if (info.type_class != H5T_FLOAT)
      throw error(info.key, std::nullopt,
                  "key '" + info.key + "' has " + class_name(info.type_class) + " elements, expected float");
  }

  // Reads all rows block by block, so damage is reported with the rows it hit.
  template <typename T>
  void read_rows(const ArrayInfo& info, const H5::DataType& memory_type, std::vector<T>& out) const {
    const hsize_t rows = info.dims[0];
    const hsize_t columns = info.dims.size() == 2 ? info.dims[1] : 1;
    out.resize(rows * columns);
    const int rank = static_cast<int>(info.dims.size());
    for (hsize_t begin = 0; begin < rows; begin += info.block_rows) {
      const hsize_t count_rows = std::min(info.block_rows, rows - begin);
      try {
        H5::DataSpace file_space = info.dataset.getSpace();
        const hsize_t offset[2] = {begin, 0};
        const hsize_t count[2] = {count_rows, columns};
        file_space.selectHyperslab(H5S_SELECT_SET, count, offset);
        H5::DataSpace memory_space(rank, count);
        info.dataset.read(out.data() + begin * columns, memory_type, memory_space, file_space);
      } catch (const H5::Exception& e) {
        throw error(info.key, begin,
                    "key '" + info.key + "' rows " + std::to_string(begin) + ".." +
                        std::to_string(begin + count_rows - 1) +
                        " cannot be read (corrupt or truncated data): " + hdf5_error_detail(e));
      }
    }
  }

  template <typename T>
  void check_finite(const ArrayInfo& info, const std::vector<T>& values) const {
    if (!options_.check_finite) return;
    const std::size_t columns = info.dims.size() == 2 ? info.dims[1] : 1;
    for (std::size_t k = 0; k < values.size(); ++k) {
      if (!std::isfinite(values[k])) {
        const std::size_t row = k / columns;
        std::string where = "key '" + info.key + "' row " + std::to_string(row);
        if (info.dims.size() == 2) where += " column " + std::to_string(k % columns);
        throw error(info.key, row, where + " is " + (std::isnan(values[k]) ? "NaN" : "Inf"));
      }
    }
  }

  std::vector<float> read_floats(const ArrayInfo& info) const {
    expect_float(info);
    std::vector<float> out;
    read_rows(info, H5::PredType::NATIVE_FLOAT, out);
    check_finite(info, out);
    return out;
  }

  std::vector<double> read_doubles(const ArrayInfo& info) const {
    expect_float(info);
    std::vector<double> out;
    read_rows(info, H5::PredType::NATIVE_DOUBLE, out);
    check_finite(info, out);
    return out;
  }

  // h5py bool enum, plain integers or 0/1 floats; every value must be 0 or 1.
  std::vector<std::uint8_t> read_bools(const ArrayInfo& info) const {
    std::vector<double> values;
    if (info.type_class == H5T_ENUM) {
      if (info.type_size != 1)
        throw error(info.key, std::nullopt,
                    "key '" + info.key + "' is an enum of " + std::to_string(info.type_size) +
                        " bytes, expected h5py's int8 bool enum {FALSE=0, TRUE=1}");
      std::vector<std::int8_t> raw;
      // Reading with the file's own enum type copies the int8 values unconverted.
      read_rows(info, info.dataset.getEnumType(), raw);
      values.assign(raw.begin(), raw.end());
    } else if (info.type_class == H5T_INTEGER || info.type_class == H5T_FLOAT) {
      read_rows(info, H5::PredType::NATIVE_DOUBLE, values);
    } else {
      throw error(info.key, std::nullopt,
                  "key '" + info.key + "' has " + class_name(info.type_class) + " elements, expected bool");
    }
    std::vector<std::uint8_t> out(values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (values[i] != 0.0 && values[i] != 1.0) {
        std::ostringstream value;
        value << values[i];
        throw error(info.key, i,
                    "key '" + info.key + "' row " + std::to_string(i) + " has value " + value.str() +
                        ", expected 0 or 1");
      }
      out[i] = values[i] != 0.0;
    }
    return out;
  }

  std::map<std::string, MetadataValue> read_metadata() const {
    std::map<std::string, MetadataValue> metadata;
    try {
      read_attributes(file_.openGroup("/"), metadata);
      if (has("metadata")) {
        if (file_.childObjType("metadata") != H5O_TYPE_GROUP)
          throw error("metadata", std::nullopt, "key 'metadata' is not a group");
        H5::Group group = file_.openGroup("metadata");
        read_attributes(group, metadata);
        read_metadata_group(group, "", metadata);
      }
    } catch (const H5::Exception& e) {
      throw error("metadata", std::nullopt, "key 'metadata' cannot be read: " + hdf5_error_detail(e));
    }
    return metadata;
  }

  DatasetError error(const std::string& key, std::optional<std::size_t> row, const std::string& detail) const {
    return DatasetError(path_, key, row, detail);
  }

  const std::string& path() const { return path_; }

 private:
  // Scalar datasets only (D4RL also keeps policy weights under metadata/: skipped).
  void read_metadata_group(const H5::Group& group, const std::string& prefix,
                           std::map<std::string, MetadataValue>& out) const {
    for (hsize_t i = 0; i < group.getNumObjs(); ++i) {
      const std::string name = group.getObjnameByIdx(i);
      const H5O_type_t type = group.childObjType(name);
      if (type == H5O_TYPE_GROUP) {
        read_metadata_group(group.openGroup(name), prefix + name + "/", out);
      } else if (type == H5O_TYPE_DATASET) {
        H5::DataSet ds = group.openDataSet(name);
        if (ds.getSpace().getSimpleExtentNpoints() != 1) continue;
        if (auto value = read_scalar(ds, ds.getTypeClass())) out[prefix + name] = *value;
      }
    }
  }

  static void read_attributes(const H5::H5Object& object, std::map<std::string, MetadataValue>& out) {
    for (int i = 0; i < object.getNumAttrs(); ++i) {
      H5::Attribute attribute = object.openAttribute(static_cast<unsigned>(i));
      if (attribute.getSpace().getSimpleExtentNpoints() != 1) continue;
      if (auto value = read_scalar(attribute, attribute.getTypeClass())) out[attribute.getName()] = *value;
    }
  }

  static std::optional<MetadataValue> read_scalar(const H5::DataSet& ds, H5T_class_t c) {
    if (c == H5T_STRING) {
      std::string s;
      ds.read(s, ds.getStrType());
      return trim_nul(s);
    }
    if (c == H5T_INTEGER) {
      std::int64_t v = 0;
      ds.read(&v, H5::PredType::NATIVE_INT64);
      return v;
    }
    if (c == H5T_FLOAT) {
      double v = 0;
      ds.read(&v, H5::PredType::NATIVE_DOUBLE);
      return v;
    }
    return std::nullopt;
  }

  static std::optional<MetadataValue> read_scalar(const H5::Attribute& a, H5T_class_t c) {
    if (c == H5T_STRING) {
      std::string s;
      a.read(a.getStrType(), s);
      return trim_nul(s);
    }
    if (c == H5T_INTEGER) {
      std::int64_t v = 0;
      a.read(H5::PredType::NATIVE_INT64, &v);
      return v;
    }
    if (c == H5T_FLOAT) {
      double v = 0;
      a.read(H5::PredType::NATIVE_DOUBLE, &v);
      return v;
    }
    return std::nullopt;
  }

  // Fixed-length strings come back padded with NULs.
  static std::string trim_nul(std::string s) {
    s.erase(std::find(s.begin(), s.end(), '\0'), s.end());
    return s;
  }

  std::string path_;
  ReadOptions options_;
  H5::H5File file_;
};

}  // namespace

Dataset read_d4rl(const std::string& path, const ReadOptions& options) {
  FileReader reader(path, options);
  // Shapes and lengths first: cheap, and most broken files fail here.
  const ArrayInfo observations = reader.open("observations", 2);
  const ArrayInfo actions = reader.open("actions", 2);
  const ArrayInfo rewards = reader.open("rewards", 1);
  const ArrayInfo terminals = reader.open("terminals", 1);
  const ArrayInfo timeouts = reader.open("timeouts", 1);
  for (const ArrayInfo* info : {&actions, &rewards, &terminals, &timeouts}) reader.expect_rows(*info, observations);
  const std::size_t observation_dim = observations.dims[1];
  if (options.expected_observation_dim && observation_dim != options.expected_observation_dim)
    throw reader.error("observations", std::nullopt,
                       "key 'observations' has " + std::to_string(observation_dim) + " columns, expected " +
                           std::to_string(options.expected_observation_dim));
  if (options.expected_action_dim && actions.dims[1] != options.expected_action_dim)
    throw reader.error("actions", std::nullopt,
                       "key 'actions' has " + std::to_string(actions.dims[1]) + " columns, expected " +
                           std::to_string(options.expected_action_dim));

  std::optional<ArrayInfo> next_observations;
  if (reader.has("next_observations")) {
    next_observations = reader.open("next_observations", 2);
    reader.expect_rows(*next_observations, observations);
    if (next_observations->dims[1] != observation_dim)
      throw reader.error("next_observations", std::nullopt,
                         "key 'next_observations' has " + std::to_string(next_observations->dims[1]) +
                             " columns but 'observations' has " + std::to_string(observation_dim));
  } else if (!options.derive_missing_next_observations) {
    throw reader.error("next_observations", std::nullopt, "missing key 'next_observations'");
  }

  std::optional<ArrayInfo> qpos, qvel;
  for (auto [key, slot] : {std::pair{"infos/qpos", &qpos}, std::pair{"infos/qvel", &qvel}}) {
    if (reader.has(key)) {
      *slot = reader.open(key, 2);
      reader.expect_rows(**slot, observations);
    } else if (options.require_infos) {
      throw reader.error(key, std::nullopt, std::string("missing key '") + key + "'");
    }
  }

  Dataset d;
  d.shape.observation_dim = observation_dim;
  d.shape.action_dim = actions.dims[1];
  d.shape.qpos_dim = qpos ? qpos->dims[1] : 0;
  d.shape.qvel_dim = qvel ? qvel->dims[1] : 0;
  d.observations = reader.read_floats(observations);
  d.actions = reader.read_floats(actions);
  d.rewards = reader.read_floats(rewards);
  d.terminals = reader.read_bools(terminals);
  d.timeouts = reader.read_bools(timeouts);
  if (qpos) d.qpos = reader.read_doubles(*qpos);
  if (qvel) d.qvel = reader.read_doubles(*qvel);
  d.metadata = reader.read_metadata();
  if (next_observations) {
    d.next_observations = reader.read_floats(*next_observations);
    return d;
  }
  d.next_observations = {};  // qlearning_dataset takes them from observations
  Dataset derived = qlearning_dataset(d);
  return derived;
}

}  // namespace hipode::data
