// D4RL-format HDF5: round trip, h5py-compatible bools, and every rejection the reader promises,
// each on a real file written by the test.
#include "data/d4rl_hdf5.hpp"

#include <H5Cpp.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

namespace hipode::data {
namespace {

namespace fs = std::filesystem;

class D4rlHdf5Test : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("hipode_data_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    H5::Exception::dontPrint();
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

// A dataset with varied values: 3 episodes (terminal, time-out, unfinished).
Dataset sample_dataset(std::size_t n, DatasetShape shape = {11, 3, 6, 6}) {
  Dataset d(shape);
  std::mt19937 gen(1);
  std::normal_distribution<float> normal;
  std::vector<float> obs(shape.observation_dim), next(shape.observation_dim), act(shape.action_dim);
  std::vector<double> qpos(shape.qpos_dim), qvel(shape.qvel_dim);
  for (std::size_t i = 0; i < n; ++i) {
    for (auto& x : obs) x = normal(gen);
    for (auto& x : next) x = normal(gen);
    for (auto& x : act) x = normal(gen);
    for (auto& x : qpos) x = normal(gen) * 1e-3 + 1.0 / 3.0;  // needs f64 to survive
    for (auto& x : qvel) x = normal(gen);
    d.append({obs, act, normal(gen), i == n / 3, i == 2 * n / 3, next, qpos, qvel});
  }
  d.metadata["algorithm"] = std::string("random");
  d.metadata["policy/name"] = std::string("uniform");
  d.metadata["seed"] = std::int64_t{1234};
  d.metadata["return_mean"] = 18.5;
  return d;
}

void expect_equal(const Dataset& a, const Dataset& b) {
  EXPECT_EQ(a.shape, b.shape);
  EXPECT_EQ(a.observations, b.observations);
  EXPECT_EQ(a.actions, b.actions);
  EXPECT_EQ(a.rewards, b.rewards);
  EXPECT_EQ(a.terminals, b.terminals);
  EXPECT_EQ(a.timeouts, b.timeouts);
  EXPECT_EQ(a.next_observations, b.next_observations);
  EXPECT_EQ(a.qpos, b.qpos);
  EXPECT_EQ(a.qvel, b.qvel);
}

// Arrays written the way another tool would, with any file type.
struct RawArray {
  H5::DataType file_type;
  std::vector<hsize_t> dims;
  std::vector<double> values;
};
using RawLayout = std::map<std::string, RawArray>;

H5::EnumType h5py_bool() {
  H5::EnumType type(H5::PredType::NATIVE_INT8);
  std::int8_t v = 0;
  type.insert("FALSE", &v);
  v = 1;
  type.insert("TRUE", &v);
  return type;
}

RawLayout valid_layout(std::size_t n, std::size_t obs = 4, std::size_t act = 2) {
  auto values = [](std::size_t count, double scale) {
    std::vector<double> v(count);
    for (std::size_t i = 0; i < count; ++i) v[i] = scale * static_cast<double>(i % 97) - 1.0;
    return v;
  };
  std::vector<double> terminals(n, 0.0), timeouts(n, 0.0);
  if (n > 3) terminals[n / 2] = 1.0;
  if (n > 0) timeouts[n - 1] = 1.0;
  RawLayout layout;
  layout["observations"] = {H5::PredType::IEEE_F32LE, {n, obs}, values(n * obs, 0.01)};
  layout["actions"] = {H5::PredType::IEEE_F32LE, {n, act}, values(n * act, 0.02)};
  layout["rewards"] = {H5::PredType::IEEE_F32LE, {n}, values(n, 0.5)};
  layout["terminals"] = {h5py_bool(), {n}, terminals};
  layout["timeouts"] = {h5py_bool(), {n}, timeouts};
  layout["next_observations"] = {H5::PredType::IEEE_F32LE, {n, obs}, values(n * obs, 0.03)};
  return layout;
}

void write_raw(const std::string& path, const RawLayout& layout) {
  H5::H5File file(path, H5F_ACC_TRUNC);
  for (const auto& [key, array] : layout) {
    if (auto slash = key.find('/'); slash != std::string::npos && !file.nameExists(key.substr(0, slash)))
      file.createGroup(key.substr(0, slash));
    H5::DataSpace space(static_cast<int>(array.dims.size()), array.dims.data());
    H5::DataSet ds = file.createDataSet(key, array.file_type, space);
    if (array.file_type.getClass() == H5T_ENUM) {
      std::vector<std::int8_t> raw(array.values.begin(), array.values.end());
      ds.write(raw.data(), array.file_type);
    } else {
      ds.write(array.values.data(), H5::PredType::NATIVE_DOUBLE);
    }
  }
}

// Runs read_d4rl, expecting a DatasetError; returns it.
DatasetError read_error(const std::string& path, const ReadOptions& options = {}) {
  try {
    read_d4rl(path, options);
  } catch (const DatasetError& e) {
    return e;
  }
  ADD_FAILURE() << "read_d4rl(" << path << ") did not throw";
  return DatasetError(path, "", std::nullopt, "no error");
}

TEST_F(D4rlHdf5Test, RoundTripIsExact) {
  const Dataset original = sample_dataset(2500);
  WriteOptions options;
  options.chunk_rows = 1000;  // several chunks, one of them partial
  write_d4rl(path("hopper.hdf5"), original, options);
  const Dataset back = read_d4rl(path("hopper.hdf5"));
  expect_equal(original, back);
  EXPECT_EQ(std::get<std::string>(back.metadata.at("algorithm")), "random");
  EXPECT_EQ(std::get<std::string>(back.metadata.at("policy/name")), "uniform");
  EXPECT_EQ(std::get<std::int64_t>(back.metadata.at("seed")), 1234);
  EXPECT_EQ(std::get<double>(back.metadata.at("return_mean")), 18.5);
}

TEST_F(D4rlHdf5Test, AppendingWriterEqualsOneShotWrite) {
  const Dataset original = sample_dataset(700);
  {
    WriteOptions options;
    options.chunk_rows = 128;
    D4rlWriter writer(path("appended.hdf5"), original.shape, options);
    for (const EpisodeRange& e : segment_episodes(original)) writer.append(original.slice(e.begin, e.end));
    writer.set_metadata("task", std::string("hopper"));
    EXPECT_EQ(writer.rows_written(), 700u);
    writer.close();
    EXPECT_THROW(writer.append(original), std::logic_error);
  }
  const Dataset back = read_d4rl(path("appended.hdf5"));
  expect_equal(original, back);
  EXPECT_EQ(std::get<std::string>(back.metadata.at("task")), "hopper");
  EXPECT_THROW(D4rlWriter(path("x.hdf5"), {3, 1, 0, 0}).append(original), std::invalid_argument);
}

// A file at the path is always whole: rows go to <path>.partial until close(); a writer given up
// on (destroyed without close, as when an error unwinds) leaves neither file, and an older file at
// the path stays as it was until the new one is finished.
TEST_F(D4rlHdf5Test, AWriterLeavesNoPartialFileBehind) {
  const Dataset original = sample_dataset(300), older = sample_dataset(50);
  write_d4rl(path("kept.hdf5"), older);
  {
    D4rlWriter writer(path("kept.hdf5"), original.shape);
    writer.append(original);
    EXPECT_TRUE(std::filesystem::exists(path("kept.hdf5.partial")));
    expect_equal(older, read_d4rl(path("kept.hdf5")));  // untouched while the new one is written
  }
  EXPECT_FALSE(std::filesystem::exists(path("kept.hdf5.partial")));
  expect_equal(older, read_d4rl(path("kept.hdf5")));
  {
    D4rlWriter writer(path("never.hdf5"), original.shape);
    writer.append(original.slice(0, 100));
  }
  EXPECT_FALSE(std::filesystem::exists(path("never.hdf5")));
  EXPECT_FALSE(std::filesystem::exists(path("never.hdf5.partial")));
  {
    D4rlWriter writer(path("kept.hdf5"), original.shape);
    writer.append(original);
    writer.close();
  }
  EXPECT_FALSE(std::filesystem::exists(path("kept.hdf5.partial")));
  expect_equal(original, read_d4rl(path("kept.hdf5")));
}

TEST_F(D4rlHdf5Test, EmptyDatasetRoundTrips) {
  const Dataset empty(DatasetShape{11, 3, 0, 0});
  write_d4rl(path("empty.hdf5"), empty);
  const Dataset back = read_d4rl(path("empty.hdf5"));
  EXPECT_EQ(back.size(), 0u);
  EXPECT_EQ(back.shape, empty.shape);
}

TEST_F(D4rlHdf5Test, LayoutTypesAndCompressionAreD4rls) {
  write_d4rl(path("layout.hdf5"), sample_dataset(100));
  H5::H5File file(path("layout.hdf5"), H5F_ACC_RDONLY);
  for (const char* key : {"terminals", "timeouts"}) {
    H5::DataSet ds = file.openDataSet(key);
    ASSERT_EQ(ds.getTypeClass(), H5T_ENUM) << key;
    H5::EnumType type = ds.getEnumType();
    EXPECT_EQ(type.getSize(), 1u);
    EXPECT_EQ(type.getNmembers(), 2);
    const hid_t base = H5Tget_super(type.getId());
    EXPECT_EQ(H5Tget_sign(base), H5T_SGN_2);  // int8, as h5py
    H5Tclose(base);
    std::int8_t v = 0;
    EXPECT_EQ(type.nameOf(&v, 16), "FALSE");
    v = 1;
    EXPECT_EQ(type.nameOf(&v, 16), "TRUE");
  }
  for (const char* key : {"observations", "actions", "rewards", "next_observations"}) {
    H5::DataSet ds = file.openDataSet(key);
    EXPECT_EQ(ds.getTypeClass(), H5T_FLOAT) << key;
    EXPECT_EQ(ds.getDataType().getSize(), 4u) << key;
    H5::DSetCreatPropList plist = ds.getCreatePlist();
    EXPECT_EQ(plist.getLayout(), H5D_CHUNKED) << key;
    ASSERT_EQ(plist.getNfilters(), 1) << key;
    unsigned flags = 0;
    size_t nelements = 1;
    unsigned level = 0;
    unsigned config = 0;
    char name[32];
    EXPECT_EQ(plist.getFilter(0, flags, nelements, &level, sizeof name, name, config), H5Z_FILTER_DEFLATE);
  }
  EXPECT_EQ(file.openDataSet("infos/qpos").getDataType().getSize(), 8u);
  EXPECT_EQ(file.openDataSet("rewards").getSpace().getSimpleExtentNdims(), 1);
}

TEST_F(D4rlHdf5Test, ReadsBoolsStoredAsPlainIntegersOrFloats) {
  for (const H5::PredType& type : {H5::PredType::STD_U8LE, H5::PredType::STD_I8LE, H5::PredType::IEEE_F32LE}) {
    RawLayout layout = valid_layout(10);
    layout["terminals"].file_type = type;
    layout["timeouts"].file_type = type;
    write_raw(path("plain.hdf5"), layout);
    const Dataset d = read_d4rl(path("plain.hdf5"));
    EXPECT_EQ(d.terminals[5], 1);
    EXPECT_EQ(d.terminals[4], 0);
    EXPECT_EQ(d.timeouts[9], 1);
  }
}

TEST_F(D4rlHdf5Test, ReadsFloat64ArraysAndH5pyStyleMetadata) {
  RawLayout layout = valid_layout(10);
  layout["observations"].file_type = H5::PredType::IEEE_F64LE;
  layout["infos/qpos"] = {H5::PredType::IEEE_F32LE, {10, 3}, std::vector<double>(30, 0.5)};
  write_raw(path("f64.hdf5"), layout);
  {
    H5::H5File file(path("f64.hdf5"), H5F_ACC_RDWR);
    H5::Group metadata = file.createGroup("metadata");
    H5::StrType fixed(H5::PredType::C_S1, 8);  // numpy bytes, NUL padded
    metadata.createDataSet("algorithm", fixed, H5::DataSpace(H5S_SCALAR)).write(std::string("SAC"), fixed);
    const std::int32_t iteration = 7;
    metadata.createAttribute("iteration", H5::PredType::STD_I32LE, H5::DataSpace(H5S_SCALAR))
        .write(H5::PredType::NATIVE_INT32, &iteration);
    const double weights[4] = {1, 2, 3, 4};  // policy weights: not metadata values
    const hsize_t dims[1] = {4};
    metadata.createDataSet("weights", H5::PredType::IEEE_F64LE, H5::DataSpace(1, dims))
        .write(weights, H5::PredType::NATIVE_DOUBLE);
  }
  const Dataset d = read_d4rl(path("f64.hdf5"));
  EXPECT_EQ(d.observations[1], 0.01f - 1.0f);
  EXPECT_EQ(d.shape.qpos_dim, 3u);
  EXPECT_EQ(d.qpos[4], 0.5);
  EXPECT_EQ(std::get<std::string>(d.metadata.at("algorithm")), "SAC");
  EXPECT_EQ(std::get<std::int64_t>(d.metadata.at("iteration")), 7);
  EXPECT_EQ(d.metadata.count("weights"), 0u);
}

TEST_F(D4rlHdf5Test, MissingKeyIsNamed) {
  for (const char* key : {"observations", "actions", "rewards", "terminals", "timeouts"}) {
    RawLayout layout = valid_layout(10);
    layout.erase(key);
    write_raw(path("missing.hdf5"), layout);
    const DatasetError e = read_error(path("missing.hdf5"));
    EXPECT_EQ(e.key(), key);
    EXPECT_EQ(std::string(e.what()), path("missing.hdf5") + ": missing key '" + key + "'");
  }
  ReadOptions strict;
  strict.require_infos = true;
  write_raw(path("noinfos.hdf5"), valid_layout(10));
  EXPECT_EQ(read_error(path("noinfos.hdf5"), strict).key(), "infos/qpos");
  strict = {};
  strict.derive_missing_next_observations = false;
  RawLayout layout = valid_layout(10);
  layout.erase("next_observations");
  write_raw(path("nonext.hdf5"), layout);
  EXPECT_EQ(read_error(path("nonext.hdf5"), strict).key(), "next_observations");
}

TEST_F(D4rlHdf5Test, MismatchedLengthsAreReportedWithBothKeys) {
  RawLayout layout = valid_layout(1000);
  layout["rewards"].dims = {999};
  layout["rewards"].values.resize(999);
  write_raw(path("hopper.hdf5"), layout);
  const DatasetError e = read_error(path("hopper.hdf5"));
  EXPECT_EQ(std::string(e.what()), path("hopper.hdf5") + ": key 'rewards' has 999 rows but 'observations' has 1000");
  EXPECT_EQ(e.key(), "rewards");

  layout = valid_layout(1000);
  layout["infos/qvel"] = {H5::PredType::IEEE_F64LE, {1001, 6}, std::vector<double>(6006, 0.0)};
  write_raw(path("qvel.hdf5"), layout);
  EXPECT_EQ(std::string(read_error(path("qvel.hdf5")).what()),
            path("qvel.hdf5") + ": key 'infos/qvel' has 1001 rows but 'observations' has 1000");
}

TEST_F(D4rlHdf5Test, WrongRanksAndShapesAreRejected) {
  RawLayout layout = valid_layout(10);
  layout["rewards"].dims = {10, 1};
  write_raw(path("rank.hdf5"), layout);
  DatasetError e = read_error(path("rank.hdf5"));
  EXPECT_EQ(e.key(), "rewards");
  EXPECT_NE(std::string(e.what()).find("has rank 2 [10, 1], expected rank 1"), std::string::npos) << e.what();

  layout = valid_layout(10);
  layout["observations"].dims = {40};
  write_raw(path("rank1obs.hdf5"), layout);
  EXPECT_EQ(read_error(path("rank1obs.hdf5")).key(), "observations");

  layout = valid_layout(10);
  layout["next_observations"].dims = {10, 5};
  layout["next_observations"].values.resize(50);
  write_raw(path("cols.hdf5"), layout);
  e = read_error(path("cols.hdf5"));
  EXPECT_EQ(std::string(e.what()), path("cols.hdf5") + ": key 'next_observations' has 5 columns but 'observations' has 4");

  write_raw(path("dims.hdf5"), valid_layout(10));
  ReadOptions expect;
  expect.expected_observation_dim = 11;
  EXPECT_EQ(read_error(path("dims.hdf5"), expect).key(), "observations");

  layout = valid_layout(10);
  layout["actions"].file_type = H5::PredType::STD_I32LE;
  write_raw(path("type.hdf5"), layout);
  e = read_error(path("type.hdf5"));
  EXPECT_NE(std::string(e.what()).find("key 'actions' has integer elements, expected float"), std::string::npos);
}

TEST_F(D4rlHdf5Test, NanAndInfAreReportedWithKeyAndRow) {
  RawLayout layout = valid_layout(100);
  layout["observations"].values[17 * 4 + 3] = std::nan("");
  write_raw(path("nan.hdf5"), layout);
  DatasetError e = read_error(path("nan.hdf5"));
  EXPECT_EQ(std::string(e.what()), path("nan.hdf5") + ": key 'observations' row 17 column 3 is NaN");
  EXPECT_EQ(e.row(), 17u);

  layout = valid_layout(100);
  layout["rewards"].values[42] = -INFINITY;
  write_raw(path("inf.hdf5"), layout);
  e = read_error(path("inf.hdf5"));
  EXPECT_EQ(std::string(e.what()), path("inf.hdf5") + ": key 'rewards' row 42 is Inf");

  ReadOptions lenient;
  lenient.check_finite = false;
  EXPECT_TRUE(std::isinf(read_d4rl(path("inf.hdf5"), lenient).rewards[42]));
}

TEST_F(D4rlHdf5Test, BoolsOtherThanZeroOrOneAreRejected) {
  RawLayout layout = valid_layout(20);
  layout["timeouts"].file_type = H5::PredType::STD_U8LE;
  layout["timeouts"].values[7] = 2;
  write_raw(path("bool.hdf5"), layout);
  const DatasetError e = read_error(path("bool.hdf5"));
  EXPECT_EQ(std::string(e.what()), path("bool.hdf5") + ": key 'timeouts' row 7 has value 2, expected 0 or 1");
}

TEST_F(D4rlHdf5Test, TruncatedCopyIsRejectedNamingTheFile) {
  write_d4rl(path("full.hdf5"), sample_dataset(5000));
  const auto size = fs::file_size(path("full.hdf5"));
  for (double fraction : {0.5, 0.99}) {
    {
      std::ifstream in(path("full.hdf5"), std::ios::binary);
      std::ofstream out(path("cut.hdf5"), std::ios::binary | std::ios::trunc);
      std::vector<char> bytes(static_cast<std::size_t>(size * fraction));
      in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
      out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    }
    const DatasetError e = read_error(path("cut.hdf5"));
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(path("cut.hdf5") + ": ", 0), 0u) << what;
    EXPECT_NE(what.find("truncated"), std::string::npos) << what;
    std::printf("[ message  ] %s\n", what.c_str());
  }
  std::ofstream(path("text.hdf5")) << "not an HDF5 file\n";
  EXPECT_NE(std::string(read_error(path("text.hdf5")).what()).find("cannot open as HDF5"), std::string::npos);
  EXPECT_NE(std::string(read_error(path("absent.hdf5")).what()).find(path("absent.hdf5")), std::string::npos);
}

TEST_F(D4rlHdf5Test, CorruptChunkIsReportedWithKeyAndRows) {
  WriteOptions options;
  options.chunk_rows = 500;
  write_d4rl(path("corrupt.hdf5"), sample_dataset(2000), options);
  haddr_t address = 0;
  hsize_t chunk_bytes = 0;
  {
    H5::H5File file(path("corrupt.hdf5"), H5F_ACC_RDONLY);
    H5::DataSet ds = file.openDataSet("observations");
    hsize_t offset[2];
    unsigned filter_mask = 0;
    H5::DataSpace space = ds.getSpace();
    ASSERT_GE(H5Dget_chunk_info(ds.getId(), space.getId(), 2, offset, &filter_mask, &address, &chunk_bytes), 0);
    ASSERT_EQ(offset[0], 1000u);  // the third chunk holds rows 1000..1499
  }
  {
    std::fstream file(path("corrupt.hdf5"), std::ios::binary | std::ios::in | std::ios::out);
    file.seekp(static_cast<std::streamoff>(address + chunk_bytes / 4));
    const std::vector<char> garbage(64, '\x5a');
    file.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
  }
  const DatasetError e = read_error(path("corrupt.hdf5"));
  EXPECT_EQ(e.key(), "observations");
  EXPECT_EQ(e.row(), 1000u);
  EXPECT_EQ(std::string(e.what()).rfind(path("corrupt.hdf5") + ": key 'observations' rows 1000..1499 cannot be read", 0), 0u)
      << e.what();
  std::printf("[ message  ] %s\n", e.what());
}

TEST_F(D4rlHdf5Test, MissingNextObservationsAreDerivedLikeQlearningDataset) {
  RawLayout layout = valid_layout(10);
  layout.erase("next_observations");
  layout["timeouts"].values = {0, 0, 0, 1, 0, 0, 0, 0, 0, 0};  // row 3 times out
  layout["terminals"].values = {0, 0, 0, 0, 0, 0, 1, 0, 0, 0};
  write_raw(path("nonext.hdf5"), layout);
  const Dataset d = read_d4rl(path("nonext.hdf5"));
  // Rows 3 (time-out) and 9 (last) dropped.
  ASSERT_EQ(d.size(), 8u);
  const std::vector<double>& obs = layout["observations"].values;
  // Kept row 3 of the result is source row 4; its successor is source row 5.
  for (int c = 0; c < 4; ++c) EXPECT_EQ(d.next_observations[3 * 4 + c], static_cast<float>(obs[5 * 4 + c]));
  EXPECT_EQ(d.terminals[5], 1);  // source row 6
  EXPECT_EQ(d.timeouts[2], 1);   // source row 2 precedes the dropped time-out
  EXPECT_EQ(std::get<std::string>(d.metadata.at("next_observations")), "derived: qlearning_dataset");
}

}  // namespace
}  // namespace hipode::data
