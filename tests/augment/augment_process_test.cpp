// hipode-augment as whole processes: a shard killed mid-training resumes from its checkpoint
// and ends bit-identical to an uninterrupted run; two shards, one per DDS vendor, learn from
// a produced stream and their synthetic stream reaches a recorder with every count
// reconciled; bad options and files are refused with the reason. Domains 201..209 (200 is launch_test.cpp's).
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "data/d4rl_hdf5.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"

using namespace hipode;
using namespace hipode::testing;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

// Small models so a test trains in seconds.
const std::vector<std::string> kSmall = {"--cvae-hidden", "64,64", "--value-hidden", "64,64", "--inverse-hidden",
                                         "64,64", "--forward-hidden", "64,64", "--forward-members", "2",
                                         "--batch-size", "128"};

std::string make_dataset(const std::string& dir, size_t rows) {
  const std::string path = dir + "/hopper-random.hdf5";
  data::write_d4rl(path, random_hopper(rows, 3));
  return path;
}

TEST(AugmentProcess, KilledShardResumesFromItsCheckpoint) {
  const std::string logs = make_log_dir(test_name());
  const std::string file = make_dataset(logs, 4000);
  auto args = [&](const std::string& run) {
    return std::vector<std::string>{"--in", file, "--out-file", logs + "/" + run + ".hdf5", "--run-dir", logs + "/" + run,
                                    "--train-steps", "3000", "--checkpoint-every", "200", "--json"} +
           kSmall;
  };
  Process straight(bin("hipode-augment"), args("straight"), logs, "straight");
  DumpOnFailure dump_straight{&straight};
  ASSERT_EQ(straight.wait(120s), 0);

  std::optional<int> killed_code;
  {
    Process first(bin("hipode-augment"), args("resumed"), logs, "first");
    DumpOnFailure dump{&first};
    // Kill mid-training, once the loss log says step 800 (checkpoints every 200 steps).
    auto lines = [&] {
      std::ifstream f(logs + "/resumed/losses.jsonl");
      int n = 0;
      for (std::string line; std::getline(f, line);) ++n;
      return n;
    };
    const auto deadline = std::chrono::steady_clock::now() + 60s * hipode::testing::time_scale();
    while (std::chrono::steady_clock::now() < deadline && first.running() && lines() < 8)
      std::this_thread::sleep_for(5ms);
    ASSERT_TRUE(first.running()) << "finished before it could be killed";
    ASSERT_TRUE(fs::exists(logs + "/resumed/augmenter.ckpt"));
    first.kill(SIGKILL);
    killed_code = first.wait(10s);
  }
  EXPECT_EQ(killed_code, 128 + SIGKILL);
  EXPECT_FALSE(fs::exists(logs + "/resumed.hdf5"));

  Process second(bin("hipode-augment"), args("resumed"), logs, "second");
  DumpOnFailure dump_second{&second};
  ASSERT_EQ(second.wait(120s), 0);
  EXPECT_NE(second.stderr_text().find("resumed from"), std::string::npos);
  const auto j = last_json(second);
  EXPECT_GE(j.value("resumed_from", 0), 200);
  EXPECT_LT(j.value("resumed_from", 0), 3000);
  EXPECT_EQ(j.value("train_steps", 0), 3000);

  const data::Dataset a = data::read_d4rl(logs + "/straight.hdf5");
  const data::Dataset b = data::read_d4rl(logs + "/resumed.hdf5");
  ASSERT_GT(a.size(), 0u);
  expect_same_rows(a, b);
  // The loss history covers the whole run once, not the killed part twice.
  std::ifstream losses(logs + "/resumed/losses.jsonl");
  int lines = 0;
  for (std::string line; std::getline(losses, line);) ++lines;
  EXPECT_EQ(lines, 30);
  for (const char* png : {"values.png", "rewards.png", "losses.png"}) EXPECT_TRUE(fs::exists(logs + "/resumed/" + png)) << png;
}

TEST(AugmentProcess, TwoShardsOnBothVendorsReconcileWithProducerAndRecorder) {
  const std::string logs = make_log_dir(test_name());
  const size_t rows = 6000;
  const std::string file = make_dataset(logs, rows);
  const int domain = 201;
  Process shard0(bin("hipode-augment"),
                 bus_args("fastdds", domain) + std::vector<std::string>{"--shard", "0", "--shards", "2", "--run-dir",
                                                                         logs + "/shard0", "--train-steps", "300",
                                                                         "--expect-readers", "1", "--json"} +
                     kSmall,
                 logs, "shard0");
  Process shard1(bin("hipode-augment"),
                 bus_args("cyclone", domain) + std::vector<std::string>{"--shard", "1", "--shards", "2", "--run-dir",
                                                                         logs + "/shard1", "--train-steps", "300",
                                                                         "--expect-readers", "1", "--json"} +
                     kSmall,
                 logs, "shard1");
  Process record(bin("hipode-record"),
                 bus_args("cyclone", domain) + std::vector<std::string>{"--stream", "synthetic", "--out",
                                                                         logs + "/synthetic.hdf5", "--writers", "2",
                                                                         "--timeout", "120", "--json"},
                 logs, "record");
  DumpOnFailure dump{&shard0, &shard1, &record};
  ASSERT_TRUE(shard0.wait_for_line("ready", 60s));
  ASSERT_TRUE(shard1.wait_for_line("ready", 60s));
  ASSERT_TRUE(record.wait_for_line("ready", 60s));
  Process produce(bin("hipode-produce"),
                  bus_args("fastdds", domain) + std::vector<std::string>{file, "--wait-readers", "2", "--expect-readers",
                                                                          "2", "--json"},
                  logs, "produce");
  DumpOnFailure dump_produce{&produce};
  ASSERT_EQ(produce.wait(60s), 0);
  ASSERT_EQ(shard0.wait(120s), 0);
  ASSERT_EQ(shard1.wait(120s), 0);
  ASSERT_EQ(record.wait(60s), 0);
  const auto p = last_json(produce), s0 = last_json(shard0), s1 = last_json(shard1), r = last_json(record);
  EXPECT_EQ(p.value("transitions", 0u), rows);
  EXPECT_EQ(s0.value("real_received", 0u), rows);
  EXPECT_EQ(s1.value("real_received", 0u), rows);
  EXPECT_EQ(s0.value("shard_transitions", 0u) + s1.value("shard_transitions", 0u), rows);
  EXPECT_GT(s0.value("shard_transitions", 0u), 0u);
  EXPECT_GT(s1.value("shard_transitions", 0u), 0u);
  EXPECT_EQ(s0.value("vendor", ""), "fastdds");
  EXPECT_EQ(s1.value("vendor", ""), "cyclone");
  for (const auto& s : {s0, s1}) {
    EXPECT_EQ(s.value("synthetic_published", 0u), s.value("accepted", 1u));
    EXPECT_EQ(s.value("accepted", 0u) + s.value("rejected", 0u), s.value("shard_transitions", 1u));
    EXPECT_EQ(s.value("complete_readers", 0u), 1u);
  }
  EXPECT_EQ(r.value("rows", 0u), s0.value("accepted", 0u) + s1.value("accepted", 0u));
  const data::Dataset synthetic = data::read_d4rl(logs + "/synthetic.hdf5");
  EXPECT_EQ(synthetic.size(), r.value("rows", 0u));
}

TEST(AugmentProcess, BadOptionsAndFilesAreRefusedWithTheReason) {
  const std::string logs = make_log_dir(test_name());
  {
    Process p(bin("hipode-augment"), {"--in", logs + "/missing.hdf5", "--out-file", logs + "/o.hdf5", "--run-dir", logs + "/r"},
              logs, "missing");
    EXPECT_EQ(p.wait(30s), 2);
    EXPECT_NE(p.stderr_text().find("missing.hdf5"), std::string::npos) << p.stderr_text();
  }
  {
    Process p(bin("hipode-augment"), {"--in", "x.hdf5", "--shard", "2", "--shards", "2"}, logs, "shard");
    EXPECT_EQ(p.wait(30s), 2);
    EXPECT_NE(p.stderr_text().find("--shard 2 must be below --shards 2"), std::string::npos) << p.stderr_text();
  }
  {
    const std::string file = make_dataset(logs, 500);
    Process p(bin("hipode-augment"), std::vector<std::string>{"--in", file, "--out-file", logs + "/o.hdf5", "--run-dir",
                                                              logs + "/r", "--train-steps", "100", "--method", "magic"} + kSmall,
              logs, "method");
    EXPECT_EQ(p.wait(30s), 2);
    EXPECT_NE(p.stderr_text().find("unknown method 'magic' (hipode, repeat, state-noise, cabi)"), std::string::npos)
        << p.stderr_text();
  }
  {
    // Another method's flag is not silently ignored; a setting the method lacks lists its settings.
    const std::string file = make_dataset(logs, 500);
    const std::vector<std::string> base{"--in", file, "--out-file", logs + "/o.hdf5", "--run-dir", logs + "/c",
                                        "--train-steps", "100", "--method", "cabi"};
    Process flag(bin("hipode-augment"), base + std::vector<std::string>{"--candidates", "3"}, logs, "cabi-flag");
    EXPECT_EQ(flag.wait(30s), 2);
    EXPECT_NE(flag.stderr_text().find("--candidates is a HIPODE option"), std::string::npos) << flag.stderr_text();
    Process setting(bin("hipode-augment"), base + std::vector<std::string>{"--method-option", "keep_fraction=0.3"}, logs,
                    "cabi-setting");
    EXPECT_EQ(setting.wait(30s), 2);
    EXPECT_NE(setting.stderr_text().find("cabi has no setting 'keep_fraction'"), std::string::npos)
        << setting.stderr_text();
    EXPECT_NE(setting.stderr_text().find("keep-fraction = 0.25"), std::string::npos) << setting.stderr_text();
  }
}

}  // namespace
