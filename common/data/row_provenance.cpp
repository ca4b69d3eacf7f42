#include "data/row_provenance.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <optional>
#include <stdexcept>

#include "data/d4rl_hdf5.hpp"

namespace hipode::data {

namespace {

template <class T>
void write_rows(H5::Group& group, const std::string& name, const H5::PredType& file_type, const H5::PredType& memory_type,
                const std::vector<T>& values) {
  const hsize_t size[1] = {values.size()};
  const hsize_t max_size[1] = {H5S_UNLIMITED};
  H5::DataSpace space(1, size, max_size);
  H5::DSetCreatPropList properties;
  H5Pset_obj_track_times(properties.getId(), false);  // the same rows make the same bytes, as write_d4rl
  const hsize_t chunk[1] = {std::max<hsize_t>(1, std::min<hsize_t>(values.size(), 4096))};
  properties.setChunk(1, chunk);
  properties.setDeflate(4);
  H5::DataSet dataset = group.createDataSet(name, file_type, space, properties);
  if (!values.empty()) dataset.write(values.data(), memory_type);
}

template <class T>
std::vector<T> read_rows(const H5::H5File& file, const std::string& path, const std::string& key,
                         const H5::PredType& memory_type) {
  if (!file.nameExists(key)) throw DatasetError(path, key, std::nullopt, "missing key '" + key + "'");
  H5::DataSet dataset = file.openDataSet(key);
  H5::DataSpace space = dataset.getSpace();
  if (space.getSimpleExtentNdims() != 1)
    throw DatasetError(path, key, std::nullopt, "key '" + key + "' is not one-dimensional");
  hsize_t n = 0;
  space.getSimpleExtentDims(&n);
  std::vector<T> values(n);
  if (n) dataset.read(values.data(), memory_type);
  return values;
}

}  // namespace

void write_row_provenance(const std::string& path, const RowProvenance& p) {
  const size_t n = p.size();
  if (p.episode_id.size() != n || p.step_id.size() != n || p.writer.size() != n)
    throw std::invalid_argument("write_row_provenance: arrays of different lengths");
  try {
    H5::H5File file(path, H5F_ACC_RDWR);
    H5::Group infos = file.nameExists("infos") ? file.openGroup("infos") : file.createGroup("infos");
    write_rows(infos, "origin", H5::PredType::STD_I8LE, H5::PredType::NATIVE_INT8, p.origin);
    write_rows(infos, "episode_id", H5::PredType::STD_I64LE, H5::PredType::NATIVE_INT64, p.episode_id);
    write_rows(infos, "step_id", H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT32, p.step_id);
    write_rows(infos, "writer", H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT32, p.writer);
    file.close();
  } catch (const H5::Exception& e) {
    throw DatasetError(path, "infos", std::nullopt, "cannot add the row provenance arrays: " + e.getDetailMsg());
  }
}

RowProvenance read_row_provenance(const std::string& path) {
  try {
    H5::H5File file(path, H5F_ACC_RDONLY);
    RowProvenance p;
    p.origin = read_rows<int8_t>(file, path, "infos/origin", H5::PredType::NATIVE_INT8);
    p.episode_id = read_rows<int64_t>(file, path, "infos/episode_id", H5::PredType::NATIVE_INT64);
    p.step_id = read_rows<int32_t>(file, path, "infos/step_id", H5::PredType::NATIVE_INT32);
    p.writer = read_rows<int32_t>(file, path, "infos/writer", H5::PredType::NATIVE_INT32);
    const size_t n = p.size();
    if (p.episode_id.size() != n || p.step_id.size() != n || p.writer.size() != n)
      throw DatasetError(path, "infos", std::nullopt, "row provenance arrays have different lengths");
    return p;
  } catch (const H5::Exception& e) {
    throw DatasetError(path, "infos", std::nullopt, "cannot read the row provenance arrays: " + e.getDetailMsg());
  }
}

}  // namespace hipode::data
