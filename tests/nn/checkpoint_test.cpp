#include "nn/checkpoint.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "nn/mlp.hpp"

namespace hipode::nn {
namespace {

namespace fs = std::filesystem;

class Checkpoint : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("hipode_nn_ckpt_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    mlp_ = Mlp({5, {7}, 2}, layout_, "actor.");
    params_ = Parameters(layout_);
    Rng rng(21);
    mlp_.init(params_, rng);
    adam_ = Adam({}, layout_);
    params_.grads().setConstant(0.5f);
    adam_.step(params_);
    adam_.step(params_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write_good() {
    const std::string path = (dir_ / "good.ckpt").string();
    CheckpointWriter writer;
    writer.add_parameters("actor", params_);
    writer.add_adam("actor", layout_, adam_);
    writer.add_int("total_steps", 1234);
    writer.write(path);
    return path;
  }

  fs::path dir_;
  ParamLayout layout_;
  Mlp mlp_;
  Parameters params_;
  Adam adam_;
};

TEST_F(Checkpoint, RoundTripIsBitExact) {
  const std::string path = write_good();
  CheckpointReader reader(path);
  Parameters loaded(layout_);
  Adam loaded_adam({}, layout_);
  reader.read_parameters("actor", loaded);
  reader.read_adam("actor", layout_, loaded_adam);
  EXPECT_EQ(0, std::memcmp(loaded.values().data(), params_.values().data(), layout_.size() * sizeof(float)));
  EXPECT_EQ(loaded_adam.state().m, adam_.state().m);
  EXPECT_EQ(loaded_adam.state().v, adam_.state().v);
  EXPECT_EQ(loaded_adam.state().step, 2);
  EXPECT_EQ(reader.read_int("total_steps"), 1234);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

void expect_error(const std::function<void()>& f, const std::vector<std::string>& fragments) {
  try {
    f();
    ADD_FAILURE() << "no CheckpointError thrown";
  } catch (const CheckpointError& e) {
    for (const auto& fragment : fragments)
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what() << " lacks " << fragment;
  }
}

TEST_F(Checkpoint, TruncatedFileNamesFileAndTruncation) {
  const std::string path = write_good();
  const auto size = fs::file_size(path);
  for (auto keep : {size - 1, size - 9, size / 2, std::uintmax_t{20}, std::uintmax_t{5}}) {
    fs::resize_file(path, keep);
    expect_error([&] { CheckpointReader reader(path); }, {path});
    write_good();
  }
  fs::resize_file(path, size / 2);
  expect_error([&] { CheckpointReader reader(path); }, {path, "truncated"});
}

TEST_F(Checkpoint, CorruptByteFailsChecksum) {
  const std::string path = write_good();
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(path) - 40));
    f.put('\x7f');
  }
  expect_error([&] { CheckpointReader reader(path); }, {path, "checksum"});
}

TEST_F(Checkpoint, ShapeMismatchNamesTensorAndShapes) {
  const std::string path = write_good();
  ParamLayout other;
  Mlp wider({5, {9}, 2}, other, "actor.");
  Parameters wrong(other);
  CheckpointReader reader(path);
  expect_error([&] { reader.read_parameters("actor", wrong); }, {path, "actor.l0.weight", "7x5", "9x5"});
  expect_error([&] { reader.read_int("missing"); }, {path, "missing"});
}

TEST_F(Checkpoint, MissingFileAndWrongMagic) {
  expect_error([&] { CheckpointReader reader((dir_ / "absent.ckpt").string()); }, {"absent.ckpt", "cannot open"});
  const std::string path = (dir_ / "text.ckpt").string();
  std::ofstream(path) << "this is not a checkpoint, just some text";
  expect_error([&] { CheckpointReader reader(path); }, {path, "magic"});
}

}  // namespace
}  // namespace hipode::nn
