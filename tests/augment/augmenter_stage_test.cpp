// The augmenter stage as a library class (augment::AugmenterStage) in this process: what
// hipode-augment runs, offline on a file, and publishing on the in-process bus. Its DDS side is
// tested as whole processes (augment_process_test.cpp).
#include "stage/augmenter_stage.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <thread>

#include "actors/rollout.hpp"
#include "bus/stream.hpp"
#include "data/d4rl_hdf5.hpp"
#include "data/row_provenance.hpp"
#include "streaming/dataset_stream.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"
#include "tasks/task.hpp"

namespace hipode::augment {
namespace {

namespace fs = std::filesystem;
using hipode::testing::expect_same_rows;

AugmenterStageConfig small_offline(const std::string& dir) {
  AugmenterStageConfig c;
  c.in_file = dir + "/hopper-random.hdf5";
  c.out_file = dir + "/synthetic.hdf5";
  c.run_dir = dir + "/run";
  c.options.settings = {{"cvae-hidden", "64,64"},   {"value-hidden", "64,64"},  {"inverse-hidden", "64,64"},
                        {"forward-hidden", "64,64"}, {"reward-hidden", "64,64"}, {"forward-members", "2"}};
  c.options.train_steps = 200;
  c.checkpoint_every = 100;
  return c;
}

TEST(AugmenterStageInProcess, OfflineWritesItsFileAndDiagnosticsAndAgainGivesTheSame) {
  const std::string dir = hipode::testing::make_log_dir(hipode::testing::test_name());
  data::write_d4rl(dir + "/hopper-random.hdf5", actors::record_random_rows(tasks::Task::make("hopper"), 2000, 3));
  AugmenterStageConfig c = small_offline(dir);
  ASSERT_EQ(c.resolve(), "");
  EXPECT_EQ(c.name, "augment/shard0");
  EXPECT_FALSE(c.needs_bus()) << "offline, not publishing";
  std::atomic<bool> stop{false};
  bool ready = false;
  const AugmenterStageResult first = AugmenterStage(c, nullptr).run(stop, [&] { ready = true; });
  ASSERT_EQ(first.exit_code, 0) << first.diagnostics.dump(2);
  EXPECT_TRUE(ready);
  const auto synthetic = first.diagnostics.value("synthetic", uint64_t(0));
  EXPECT_GT(synthetic, 0u);
  EXPECT_EQ(first.diagnostics.value("train_steps", 0), 200);
  EXPECT_EQ(first.diagnostics.value("resumed_from", -1), 0);
  const data::Dataset file = data::read_d4rl(c.out_file);
  EXPECT_EQ(file.size(), synthetic);
  EXPECT_EQ(data::read_row_provenance(c.out_file).size(), synthetic);
  for (const char* f : {"augmenter.ckpt", "losses.jsonl", "config.json", "diagnostics.json", "values.png"})
    EXPECT_TRUE(fs::exists(c.run_dir + "/" + f)) << f;

  // Once more on the same run folder: resumed from the checkpoint, trained no further, the same data.
  const AugmenterStageResult again = AugmenterStage(c, nullptr).run(stop);
  ASSERT_EQ(again.exit_code, 0) << again.diagnostics.dump(2);
  EXPECT_EQ(again.diagnostics.value("resumed_from", -1), 200);
  EXPECT_EQ(again.diagnostics.value("synthetic", uint64_t(0)), synthetic);
  EXPECT_EQ(data::read_d4rl(c.out_file).observations, file.observations);
}

// Stopped part-way through generation (SIGTERM in hipode-augment), the stage writes nothing and
// exits 1, keeping the trained checkpoint; the next run makes the file an uninterrupted run makes.
// (Once it wrote the part it had made as if it were all: 183 074 of 701 045 transitions of
// hopper-random, which the learners then refused.)
TEST(AugmenterStageInProcess, StoppedWhileGeneratingItWritesNothingAndTheNextRunMakesTheWholeFile) {
  const std::string dir = hipode::testing::make_log_dir(hipode::testing::test_name());
  // 40 000 states: three blocks of generation.
  data::write_d4rl(dir + "/hopper-random.hdf5", actors::record_random_rows(tasks::Task::make("hopper"), 40000, 5));
  AugmenterStageConfig stopped = small_offline(dir);
  std::atomic<bool> stop{false};
  std::size_t blocks = 0;
  stopped.on_generating = [&](std::size_t done, std::size_t total) {
    ++blocks;
    if (done < total) stop = true;  // after the first block
  };
  ASSERT_EQ(stopped.resolve(), "");
  const AugmenterStageResult interrupted = AugmenterStage(stopped, nullptr).run(stop);
  EXPECT_EQ(interrupted.exit_code, 1);
  EXPECT_EQ(blocks, 1u);
  EXPECT_FALSE(fs::exists(stopped.out_file)) << "a part of the synthetic data was written as the whole";
  EXPECT_TRUE(fs::exists(stopped.run_dir + "/augmenter.ckpt"));

  AugmenterStageConfig resumed = small_offline(dir);
  ASSERT_EQ(resumed.resolve(), "");
  stop = false;
  const AugmenterStageResult after = AugmenterStage(resumed, nullptr).run(stop);
  ASSERT_EQ(after.exit_code, 0) << after.diagnostics.dump(2);
  EXPECT_EQ(after.diagnostics.value("resumed_from", -1), 200) << "trained no further";

  AugmenterStageConfig straight = small_offline(dir);
  straight.out_file = dir + "/straight.hdf5";
  straight.run_dir = dir + "/straight";
  ASSERT_EQ(straight.resolve(), "");
  const AugmenterStageResult whole = AugmenterStage(straight, nullptr).run(stop);
  ASSERT_EQ(whole.exit_code, 0) << whole.diagnostics.dump(2);
  const data::Dataset a = data::read_d4rl(resumed.out_file), b = data::read_d4rl(straight.out_file);
  ASSERT_GT(b.size(), 16384u) << "more than one block's worth";
  expect_same_rows(a, b);
}

// The synthetic stream goes out by the producers' path (streaming::publish_rows): with two batches
// kept for repairs, batches lost on their first send are made again from the synthetic rows, and a
// reader ends with exactly the rows of the file the stage wrote.
TEST(AugmenterStageInProcess, PublishesByTheProducersPathAndMakesLostBatchesAgainFromItsRows) {
  const std::string dir = hipode::testing::make_log_dir(hipode::testing::test_name());
  data::write_d4rl(dir + "/hopper-random.hdf5", actors::record_random_rows(tasks::Task::make("hopper"), 2000, 3));
  AugmenterStageConfig c = small_offline(dir);
  c.publish_offline = true;
  c.out_stream = "synthetic";
  c.batch = 100;
  c.replay_capacity = 2;
  c.drop_first_send = {0, 1, 5};  // long out of the two kept by the time they are asked for
  c.expect_readers = 1;
  c.linger_s = 60;
  ASSERT_EQ(c.resolve(), "");
  bus::BusConfig config = bus::BusConfig::from_environment();
  config.vendor = bus::Vendor::InProcess;
  config.domain_id = 201;
  const auto stage_side = bus::make_participant(config), reader_side = bus::make_participant(config);
  bus::StreamReaderOptions ro;
  ro.stream = "synthetic";
  ro.reader_name = "watcher";
  bus::StreamReader reader(*reader_side, ro);
  std::atomic<bool> stop{false};
  AugmenterStageResult result;
  std::thread stage([&] { result = AugmenterStage(c, stage_side.get()).run(stop); });
  std::map<uint64_t, msg::TransitionBatch> by_seq;
  std::vector<msg::TransitionBatch> got;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!reader.done() && std::chrono::steady_clock::now() < deadline) {
    got.clear();
    reader.poll(got, std::chrono::milliseconds(20));
    for (auto& b : got) by_seq.emplace(b.seq, std::move(b));
  }
  stage.join();
  ASSERT_EQ(result.exit_code, 0) << result.diagnostics.dump(2);
  EXPECT_TRUE(reader.report().complete) << reader.report().to_json().dump(2);
  EXPECT_GE(result.diagnostics.value("batches_resent", 0), 3) << result.diagnostics.dump(2);
  const data::Dataset file = data::read_d4rl(c.out_file);
  data::Dataset received(file.shape);
  for (const auto& [seq, b] : by_seq) streaming::append_batch(b, received);
  expect_same_rows(received, file);
}

TEST(AugmenterStageInProcess, CabiRunsThroughTheSameStageAndResumes) {
  const std::string dir = hipode::testing::make_log_dir(hipode::testing::test_name());
  data::write_d4rl(dir + "/hopper-random.hdf5", actors::record_random_rows(tasks::Task::make("hopper"), 2000, 3));
  AugmenterStageConfig c;
  c.in_file = dir + "/hopper-random.hdf5";
  c.out_file = dir + "/synthetic.hdf5";
  c.run_dir = dir + "/run";
  c.method = "cabi";
  c.options.train_steps = 200;
  c.options.settings = {{"members", "2"}, {"model-hidden", "64,64"}, {"vae-hidden", "64,64"},
                        {"termination-hidden", "64,64"}};
  c.checkpoint_every = 100;
  ASSERT_EQ(c.resolve(), "");
  std::atomic<bool> stop{false};
  const AugmenterStageResult first = AugmenterStage(c, nullptr).run(stop);
  ASSERT_EQ(first.exit_code, 0) << first.diagnostics.dump(2);
  const nlohmann::json& d = first.diagnostics;
  EXPECT_EQ(d.value("method", ""), "cabi");
  const auto synthetic = d.value("synthetic", uint64_t(0));
  EXPECT_EQ(synthetic, d.value("accepted", uint64_t(1)));
  EXPECT_GT(d.value("accepted_backward", 0), 0);
  EXPECT_TRUE(d.contains("fidelity")) << "measured against the simulator as HIPODE's";
  // Every row its own episode: a terminal or a timeout ends each, so no reader joins two.
  const data::Dataset file = data::read_d4rl(c.out_file);
  ASSERT_EQ(file.size(), synthetic);
  for (size_t i = 0; i < file.size(); ++i) ASSERT_TRUE(file.terminals[i] || file.timeouts[i]) << "row " << i;
  EXPECT_NE(data::to_string(file.metadata.at("generator_id")).find("hipode-augment/cabi/"), std::string::npos);
  for (const char* f : {"augmenter.ckpt", "losses.jsonl", "config.json", "check_distances.png", "models.png"})
    EXPECT_TRUE(fs::exists(c.run_dir + "/" + f)) << f;

  const AugmenterStageResult again = AugmenterStage(c, nullptr).run(stop);
  ASSERT_EQ(again.exit_code, 0) << again.diagnostics.dump(2);
  EXPECT_EQ(again.diagnostics.value("resumed_from", -1), 200);
  EXPECT_EQ(data::read_d4rl(c.out_file).observations, file.observations);

  // A HIPODE checkpoint in the run folder is not CABI's: refused, naming the cause.
  AugmenterStageConfig hipode = small_offline(dir);
  hipode.run_dir = c.run_dir;
  EXPECT_EQ(AugmenterStage(hipode, nullptr).run(stop).exit_code, 2);
}

TEST(AugmenterStageInProcess, ConfigurationsThatCannotRunAreRefusedBeforeAnythingStarts) {
  AugmenterStageConfig shard;
  shard.shard = 2;
  shard.shards = 2;
  EXPECT_EQ(shard.resolve(), "--shard 2 must be below --shards 2");
  AugmenterStageConfig nothing;
  nothing.in_file = "real.hdf5";
  EXPECT_EQ(nothing.resolve(), "offline mode writes nothing: give --out-file FILE (and/or --publish-offline)");
  AugmenterStageConfig online;
  ASSERT_EQ(online.resolve(), "");
  EXPECT_EQ(online.out_stream, "synthetic");
  EXPECT_TRUE(online.needs_bus());
  EXPECT_THROW(AugmenterStage(online, nullptr), std::invalid_argument);
  AugmenterStageConfig unknown;
  unknown.method = "mopo";
  EXPECT_EQ(unknown.resolve(), "unknown method 'mopo' (hipode, repeat, state-noise, cabi)");
}

}  // namespace
}  // namespace hipode::augment
