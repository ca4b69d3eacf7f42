// Reproducible learners: the replay's canonical order in process; then hipode-learn as whole
// processes: a SIGKILLed run resumes to the bytes of an uninterrupted one, a mixing learner fed by
// two synthetic shards gives the same metrics byte for byte with the shards' vendors swapped, and
// a learner on the files gives the same as one on their streams. DDS domains 180..183.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "data/d4rl_hdf5.hpp"
#include "learn/mixed_replay.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"

using namespace hipode;
using namespace hipode::testing;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

const std::string kLearn = bin("hipode-learn");
const std::string kProduce = bin("hipode-produce");

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Transitions first .. first + count - 1 of a numbered set: transition m has obs[0] = m and the
// rest of its content a function of m, so the same m is the same row in whatever batch it comes.
msg::TransitionBatch rows(uint32_t count, uint32_t first, float reward) {
  msg::TransitionBatch b;
  b.resize(count, 2, 1);
  for (uint32_t i = 0; i < count; ++i) {
    const uint32_t m = first + i;
    b.obs[2 * i] = float(m);
    b.obs[2 * i + 1] = 0.5f;
    b.next_obs[2 * i] = float(m) + 1;
    b.next_obs[2 * i + 1] = 0.25f;
    b.actions[i] = 0.1f * float(m % 7);
    b.rewards[i] = reward;
    b.terminals[i] = m % 5 == 0;
  }
  return b;
}

struct Files {
  std::string dir, real, synthetic;
};
// 4000 real and 3000 "synthetic" random-policy hopper rows, made once for the binary.
const Files& files() {
  static const Files f = [] {
    Files out;
    out.dir = make_log_dir("ReproducibleSources-" + std::to_string(::getpid()));
    out.real = out.dir + "/hopper-real-4000.hdf5";
    out.synthetic = out.dir + "/hopper-synthetic-3000.hdf5";
    data::write_d4rl(out.real, random_hopper(4000, 31));
    data::write_d4rl(out.synthetic, random_hopper(3000, 32));
    return out;
  }();
  return f;
}

std::vector<std::string> file_learner(const std::string& run_dir, const std::vector<std::string>& extra = {}) {
  return std::vector<std::string>{"--algo", "td3bc", "--real-file", files().real, "--synthetic-file", files().synthetic,
                                  "--synthetic-share", "0.25", "--steps", "600", "--eval-every", "200",
                                  "--eval-episodes", "2", "--log-every", "50", "--run-dir", run_dir, "--json"} +
         extra;
}

void expect_same_run(const fs::path& a, const fs::path& b, bool with_policy = true) {
  for (const char* file : {"metrics.jsonl", "evaluations.csv"}) {
    const std::string x = file_bytes(a / file), y = file_bytes(b / file);
    EXPECT_FALSE(x.empty()) << (a / file);
    EXPECT_EQ(x, y) << file << " of " << a << " and " << b << " differ";
  }
  if (with_policy) {
    EXPECT_EQ(file_bytes(a / "policy.ckpt"), file_bytes(b / "policy.ckpt")) << "policy.ckpt differs";
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// In process.

TEST(CanonicalReplay, OrderOfArrivalAndShardingAreForgotten) {
  // The same 300 real and 120 synthetic rows, arriving whole and in order, or in pieces, shuffled.
  learn::MixedReplay one(2, 1, 0.2), other(2, 1, 0.2);
  one.add(rows(300, 0, 0), learn::DataSide::Real);
  one.add(rows(120, 1000, 1), learn::DataSide::Synthetic);
  other.add(rows(70, 1050, 1), learn::DataSide::Synthetic);
  other.add(rows(200, 100, 0), learn::DataSide::Real);
  other.add(rows(50, 1000, 1), learn::DataSide::Synthetic);
  other.add(rows(100, 0, 0), learn::DataSide::Real);
  EXPECT_NE(one.content_digest(), other.content_digest()) << "the digest must see the order";
  one.canonicalize();
  other.canonicalize();
  EXPECT_EQ(one.content_digest(), other.content_digest());
  ASSERT_EQ(one.real().obs, other.real().obs);
  ASSERT_EQ(one.synthetic().rewards, other.synthetic().rewards);
  // The same batches follow from the same seed.
  nn::Rng r1(5), r2(5);
  nn::Batch b1, b2;
  const auto identity = nn::StateNormalizer::identity(2);
  for (int i = 0; i < 10; ++i) {
    one.sample(identity, 64, r1, b1);
    other.sample(identity, 64, r2, b2);
    ASSERT_EQ(b1.obs, b2.obs);
    ASSERT_EQ(b1.terminals, b2.terminals);
  }
  // Every row is still there once (a permutation, not a resample).
  std::vector<float> marks;
  for (std::size_t i = 0; i < one.real().size(); ++i) marks.push_back(one.real().obs[2 * i]);
  std::sort(marks.begin(), marks.end());
  for (std::size_t i = 0; i < marks.size(); ++i) ASSERT_EQ(marks[i], float(i));
}

TEST(CanonicalReplay, SyntheticLimitKeepsTheSameSubsampleWhateverTheOrder) {
  learn::MixedReplay one(2, 1, 0.5), other(2, 1, 0.5);
  one.add(rows(10, 0, 0), learn::DataSide::Real);
  other.add(rows(10, 0, 0), learn::DataSide::Real);
  one.add(rows(100, 500, 1), learn::DataSide::Synthetic);
  other.add(rows(60, 540, 1), learn::DataSide::Synthetic);
  other.add(rows(40, 500, 1), learn::DataSide::Synthetic);
  one.canonicalize();
  other.canonicalize();
  one.limit_synthetic(30);
  other.limit_synthetic(30);
  EXPECT_EQ(one.synthetic().size(), 30u);
  EXPECT_EQ(one.synthetic().obs, other.synthetic().obs);
  EXPECT_EQ(one.synthetic().next_obs.size(), 60u);
  // Not simply the first rows of either arrival order: the subsample is spread over the data.
  float lowest = 1e9f, highest = 0;
  for (std::size_t i = 0; i < 30; ++i) {
    lowest = std::min(lowest, one.synthetic().obs[2 * i]);
    highest = std::max(highest, one.synthetic().obs[2 * i]);
  }
  EXPECT_LT(lowest, 530.0f);
  EXPECT_GT(highest, 570.0f);
  EXPECT_THROW(one.limit_synthetic(31), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Whole processes.

TEST(LearnCheckpoint, SigkillMidRunThenTheSameCommandEndsBitIdentical) {
  const std::string logs = make_log_dir(test_name());
  Process straight(kLearn, file_learner(logs + "/straight"), logs, "straight");
  ASSERT_EQ(straight.wait(120s).value_or(-1), 0) << straight.stderr_text();

  const auto cut_args = file_learner(logs + "/cut", {"--checkpoint-every", "100"});
  {
    Process cut(kLearn, cut_args, logs, "cut-1");
    // Killed once the first checkpoint is out and before the end.
    const auto deadline = std::chrono::steady_clock::now() + 60s * hipode::testing::time_scale();
    while (!fs::exists(logs + "/cut/checkpoint.ckpt") && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(5ms);
    ASSERT_TRUE(fs::exists(logs + "/cut/checkpoint.ckpt")) << cut.stderr_text();
    std::this_thread::sleep_for(150ms);
    cut.kill(SIGKILL);
    cut.wait(10s);
  }
  Process resumed(kLearn, cut_args, logs, "cut-2");
  ASSERT_EQ(resumed.wait(120s).value_or(-1), 0) << resumed.stderr_text();
  const auto report = last_json(resumed);
  EXPECT_GT(report.value("resumed_from", 0), 0) << resumed.stderr_text();
  EXPECT_LT(report.value("resumed_from", 0), 600);
  expect_same_run(logs + "/straight", logs + "/cut");

  // Other settings on the same folder are refused, naming what to do.
  Process other_seed(kLearn, cut_args + std::vector<std::string>{"--seed", "3"}, logs, "other-seed");
  EXPECT_EQ(other_seed.wait(60s).value_or(-1), 2);
  EXPECT_NE(other_seed.stderr_text().find("other settings"), std::string::npos) << other_seed.stderr_text();
  EXPECT_NE(other_seed.stderr_text().find("--fresh"), std::string::npos);
}

TEST(LearnCheckpoint, SigtermCheckpointsAndTheSameCommandEndsBitIdentical) {
  const std::string logs = make_log_dir(test_name());
  Process straight(kLearn, file_learner(logs + "/straight"), logs, "straight");
  ASSERT_EQ(straight.wait(120s).value_or(-1), 0) << straight.stderr_text();
  const auto args = file_learner(logs + "/stopped", {"--checkpoint-every", "100000"});
  {
    Process stopped(kLearn, args, logs, "stopped-1");
    ASSERT_TRUE(stopped.wait_for_line("training", 60s)) << stopped.stderr_text();
    // Stopped once it has trained (the first evaluation, step 200, is in evaluations.csv), not a
    // fixed time after it started: a starved learner could have made no step at all by then.
    const fs::path evaluations = logs + "/stopped/evaluations.csv";
    auto evaluated = [&] {
      std::ifstream csv(evaluations);
      std::string header, row;
      return std::getline(csv, header) && std::getline(csv, row) && !row.empty();
    };
    for (const auto deadline = std::chrono::steady_clock::now() + 60s * hipode::testing::time_scale();
         !evaluated() && stopped.running() && std::chrono::steady_clock::now() < deadline;)
      std::this_thread::sleep_for(5ms);
    ASSERT_TRUE(evaluated()) << stopped.stderr_text();
    stopped.kill(SIGTERM);
    ASSERT_EQ(stopped.wait(30s).value_or(-1), 1) << stopped.stderr_text();
    const auto report = last_json(stopped);
    ASSERT_TRUE(report.value("interrupted", false));
    ASSERT_LT(report.value("steps", 600), 600) << "the run ended before SIGTERM: nothing was tested";
  }
  Process resumed(kLearn, args, logs, "stopped-2");
  ASSERT_EQ(resumed.wait(120s).value_or(-1), 0) << resumed.stderr_text();
  EXPECT_GT(last_json(resumed).value("resumed_from", 0), 0);
  expect_same_run(logs + "/straight", logs + "/stopped");
}

// The synthetic file split over two producer shards, one per vendor, then the vendors swapped; and
// the same data from the files. Every run trains on the same canonical replay: the same bytes.
TEST(LearnReproducible, SwappedShardVendorsAndFilesGiveByteIdenticalMetrics) {
  const std::string logs = make_log_dir(test_name());
  const Files& f = files();
  auto bus_run = [&](int domain, const std::string& shard0_vendor, const std::string& shard1_vendor,
                     const std::string& learner_vendor, const std::string& label) {
    Process learner(kLearn,
                    bus_args(learner_vendor, domain) +
                        std::vector<std::string>{"--algo", "td3bc", "--synthetic-stream", "synthetic",
                                                 "--synthetic-share", "0.25", "--min-synthetic", "100000000", "--steps",
                                                 "600", "--eval-every", "200", "--eval-episodes", "2", "--log-every",
                                                 "50", "--timeout", "90", "--run-dir", logs + "/" + label, "--json"},
                    logs, label + "-learn");
    EXPECT_TRUE(learner.wait_for_line("ready", 60s)) << learner.stderr_text();
    auto producer = [&](const std::string& vendor, const std::vector<std::string>& args, const std::string& name) {
      return std::make_unique<Process>(
          kProduce,
          bus_args(vendor, domain) +
              std::vector<std::string>{"--batch", "173", "--wait-readers", "1", "--expect-readers", "1", "--linger", "60",
                                       "--json"} +
              args,
          logs, label + "-" + name);
    };
    auto real = producer(learner_vendor == "fastdds" ? "cyclone" : "fastdds", {f.real}, "real");
    const std::vector<std::string> synthetic{"--stream", "synthetic", "--origin", "synthetic", "--generator-id",
                                             "test/shards", "--shards", "2"};
    auto shard0 = producer(shard0_vendor, std::vector<std::string>{f.synthetic, "--shard", "0", "--name", "augment/shard0"} + synthetic,
                           "shard0");
    auto shard1 = producer(shard1_vendor, std::vector<std::string>{f.synthetic, "--shard", "1", "--name", "augment/shard1"} + synthetic,
                           "shard1");
    const auto rc = learner.wait(150s);
    EXPECT_EQ(rc.value_or(-1), 0) << learner.stderr_text();
    for (auto* p : {real.get(), shard0.get(), shard1.get()}) EXPECT_EQ(p->wait(60s).value_or(-1), 0) << p->stderr_text();
    const auto report = last_json(learner);
    EXPECT_TRUE(report.value("canonical_order", false));
    EXPECT_EQ(report.value("synthetic_received", 0), 3000);
  };
  bus_run(180, "fastdds", "cyclone", "fastdds", "mix-a");
  bus_run(181, "cyclone", "fastdds", "cyclone", "mix-b");
  expect_same_run(logs + "/mix-a", logs + "/mix-b");
  Process from_files(kLearn, file_learner(logs + "/files"), logs, "files");
  ASSERT_EQ(from_files.wait(120s).value_or(-1), 0) << from_files.stderr_text();
  expect_same_run(logs + "/mix-a", logs + "/files");
}

TEST(LearnFiles, BadFilesAndMixedInputsExit2NamingTheProblem) {
  const std::string logs = make_log_dir(test_name());
  // A "synthetic" file of another task's dims.
  const std::string cheetah = logs + "/cheetah.hdf5";
  data::write_d4rl(cheetah, actors::record_random_rows(tasks::Task::make("halfcheetah"), 300, 1, false));
  Process dims(kLearn, {"--algo", "td3bc", "--real-file", files().real, "--synthetic-file", cheetah, "--run-dir",
                        logs + "/dims"},
               logs, "dims");
  EXPECT_EQ(dims.wait(60s).value_or(-1), 2);
  EXPECT_NE(dims.stderr_text().find("cheetah.hdf5"), std::string::npos) << dims.stderr_text();
  Process missing(kLearn, {"--algo", "td3bc", "--real-file", logs + "/nope.hdf5"}, logs, "missing");
  EXPECT_EQ(missing.wait(60s).value_or(-1), 2);
  EXPECT_NE(missing.stderr_text().find("nope.hdf5"), std::string::npos) << missing.stderr_text();
  Process mixed(kLearn, {"--algo", "td3bc", "--real-file", files().real, "--synthetic-stream", "synthetic"}, logs, "mixed");
  EXPECT_EQ(mixed.wait(60s).value_or(-1), 2);
  Process too_few(kLearn, file_learner(logs + "/few", {"--synthetic-amount", "1.0"}), logs, "too-few");
  EXPECT_EQ(too_few.wait(60s).value_or(-1), 2);
  EXPECT_NE(too_few.stderr_text().find("asks for 4000 synthetic transitions"), std::string::npos) << too_few.stderr_text();
  Process amount(kLearn, file_learner(logs + "/amount", {"--synthetic-amount", "0.5"}), logs, "amount");
  ASSERT_EQ(amount.wait(60s).value_or(-1), 0) << amount.stderr_text();
  EXPECT_EQ(last_json(amount).value("synthetic_received", 0), 2000);
}
