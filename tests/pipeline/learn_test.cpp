// hipode-learn: the mixed replay, the dims check and the learning curve in process; then the
// learner as a whole process over loopback DDS against hipode-produce / hipode-send-pattern of the
// other vendor, with real MuJoCo evaluations. Each process test has its own DDS domain (160..179).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <numeric>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "actors/rollout.hpp"
#include "stage/augmenter_stage.hpp"
#include "bus/dims_check.hpp"
#include "bus/stream.hpp"
#include "bus/status.hpp"
#include "data/d4rl_hdf5.hpp"
#include "learn/learner_stage.hpp"
#include "learn/learning_curve.hpp"
#include "learn/mixed_replay.hpp"
#include "plot/plot.hpp"
#include "streaming/dataset_stream.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"
#include "tasks/task.hpp"

using hipode::testing::make_log_dir;
using hipode::testing::Process;
using namespace hipode::testing;
using nlohmann::json;
using namespace hipode;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

const std::string kLearn = std::string(HIPODE_BIN_DIR) + "/hipode-learn";
const std::string kProduce = std::string(HIPODE_BIN_DIR) + "/hipode-produce";
const std::string kSendPattern = std::string(HIPODE_BIN_DIR) + "/hipode-send-pattern";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();  // json::value(key, kNaN) would read a float

json read_json(const fs::path& path) {
  std::ifstream in(path);
  return json::parse(in);
}

// A batch of `count` transitions whose reward is `reward` and whose obs[0] is first_index + i,
// so a sampled column tells which transition it is.
msg::TransitionBatch marked_batch(uint32_t count, uint32_t obs_dim, uint32_t act_dim, float reward, float first_index) {
  msg::TransitionBatch b;
  b.resize(count, obs_dim, act_dim);
  for (uint32_t i = 0; i < count; ++i) {
    for (uint32_t k = 0; k < obs_dim; ++k) b.obs[i * obs_dim + k] = b.next_obs[i * obs_dim + k] = k ? 0.5f : first_index + float(i);
    for (uint32_t k = 0; k < act_dim; ++k) b.actions[i * act_dim + k] = 0.1f;
    b.rewards[i] = reward;
    b.terminals[i] = 0;
  }
  return b;
}

// Shared source files, made once for the whole binary: 5000 real and 2000 "synthetic" rows.
struct Sources {
  std::string dir, real, synthetic;
};
const Sources& sources() {
  static const Sources s = [] {
    Sources out;
    out.dir = make_log_dir("LearnSources-" + std::to_string(::getpid()));
    out.real = out.dir + "/hopper-random-5000.hdf5";
    out.synthetic = out.dir + "/hopper-random-2000.hdf5";
    data::write_d4rl(out.real, random_hopper(5000, 21));
    data::write_d4rl(out.synthetic, random_hopper(2000, 22));
    return out;
  }();
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// In process.

TEST(MixedReplay, EveryBatchHoldsExactlyTheSyntheticShare) {
  learn::MixedReplay replay(2, 1, 0.1);
  replay.add(marked_batch(1000, 2, 1, 0.0f, 0), learn::DataSide::Real);
  replay.add(marked_batch(50, 2, 1, 1.0f, 0), learn::DataSide::Synthetic);
  const nn::StateNormalizer identity = nn::StateNormalizer::identity(2);
  nn::Rng rng(1);
  nn::Batch batch;
  for (int batch_size : {256, 100, 7, 1}) {
    const int expected = int(std::lround(0.1 * batch_size));
    EXPECT_EQ(replay.synthetic_in_batch(batch_size), expected);
    for (int trial = 0; trial < 20; ++trial) {
      replay.sample(identity, batch_size, rng, batch);
      ASSERT_EQ(batch.size(), batch_size);
      EXPECT_EQ(int(batch.rewards.sum()), expected) << "batch " << batch_size;
    }
  }
  learn::MixedReplay half(2, 1, 0.5);
  half.add(marked_batch(10, 2, 1, 0.0f, 0), learn::DataSide::Real);
  half.add(marked_batch(10, 2, 1, 1.0f, 0), learn::DataSide::Synthetic);
  EXPECT_EQ(half.synthetic_in_batch(256), 128);
  half.sample(identity, 256, rng, batch);
  EXPECT_EQ(batch.rewards.sum(), 128.0f);
}

TEST(MixedReplay, OnlyRealWhileNoSyntheticDataArrived) {
  learn::MixedReplay replay(2, 1, 0.25);
  EXPECT_FALSE(replay.can_sample(64));
  replay.add(marked_batch(100, 2, 1, 0.0f, 0), learn::DataSide::Real);
  EXPECT_EQ(replay.synthetic_in_batch(64), 0);
  nn::Rng rng(2);
  nn::Batch batch;
  replay.sample(nn::StateNormalizer::identity(2), 64, rng, batch);
  EXPECT_EQ(batch.rewards.sum(), 0.0f);
  replay.add(marked_batch(10, 2, 1, 1.0f, 0), learn::DataSide::Synthetic);
  EXPECT_EQ(replay.synthetic_in_batch(64), 16);
  EXPECT_THROW(replay.add(marked_batch(10, 3, 1, 1.0f, 0), learn::DataSide::Synthetic), std::invalid_argument);
}

TEST(MixedReplay, GrowsWhileSamplingAndSamplesUniformlyWithReplacement) {
  learn::MixedReplay replay(1, 1, 0.0);
  replay.add(marked_batch(100, 1, 1, 0.0f, 0), learn::DataSide::Real);
  nn::Rng rng(3);
  nn::Batch batch;
  const nn::StateNormalizer identity = nn::StateNormalizer::identity(1);
  float highest = 0;
  for (int i = 0; i < 50; ++i) {
    replay.sample(identity, 64, rng, batch);
    highest = std::max(highest, batch.obs.maxCoeff());
  }
  EXPECT_LT(highest, 100.0f);
  const float* storage = batch.obs.data();
  replay.add(marked_batch(900, 1, 1, 0.0f, 100), learn::DataSide::Real);  // rows 100..999 arrive
  std::vector<int> hits(10, 0);
  for (int i = 0; i < 200; ++i) {
    replay.sample(identity, 64, rng, batch);
    for (int c = 0; c < 64; ++c) ++hits[int(batch.obs(0, c)) / 100];
  }
  EXPECT_EQ(batch.obs.data(), storage) << "the batch was reallocated";
  // 12800 draws over 1000 rows: each tenth gets about 1280.
  for (int h : hits) EXPECT_NEAR(h, 1280, 200);
}

TEST(MixedReplay, NormalizerComesFromTheRealDescriptionWithCorlsEpsilon) {
  learn::MixedReplay replay(2, 1, 0.0);
  replay.add(marked_batch(10, 2, 1, 0.0f, 0), learn::DataSide::Real);
  msg::DatasetDescription d;
  d.stream = "real";
  d.obs_mean = {1.0f, 2.0f};
  d.obs_std = {3.0f, 0.0f};
  std::string source;
  const auto n = learn::real_stream_normalizer(d, replay.real(), source);
  EXPECT_FLOAT_EQ(n.mean(0), 1.0f);
  EXPECT_FLOAT_EQ(n.std(0), 3.001f);
  EXPECT_FLOAT_EQ(n.std(1), 0.001f);
  EXPECT_NE(source.find("description"), std::string::npos);
  const auto fitted = learn::real_stream_normalizer(std::nullopt, replay.real(), source);
  EXPECT_FLOAT_EQ(fitted.mean(0), 4.5f);  // obs[0] = 0..9
  EXPECT_NE(source.find("fitted"), std::string::npos);
}

TEST(DimsCheck, RejectsOtherDimsAndMovesThemToRejectedInTheReport) {
  bus::DimsCheck check({"real", "synthetic"});
  msg::TransitionBatch good = marked_batch(4, 11, 3, 0, 0), bad = marked_batch(8, 5, 3, 0, 0);
  bad.writer_name = "augment/0";
  bad.writer_id = 7;
  bad.seq = 2;
  EXPECT_TRUE(check.admit(1, good, 11, 3));
  EXPECT_FALSE(check.admit(1, bad, 11, 3));
  bus::StreamReport report;
  report.stream = "synthetic";
  report.batches_accepted = 2;
  report.transitions_accepted = 12;
  bus::WriterReport w;
  w.writer_id = 7;
  w.batches_accepted = 2;
  w.transitions_accepted = 12;
  report.writers.push_back(w);
  const auto adjusted = check.adjust(1, report);
  EXPECT_EQ(adjusted.batches_accepted, 1u);
  EXPECT_EQ(adjusted.batches_rejected, 1u);
  EXPECT_EQ(adjusted.transitions_accepted, 4u);
  EXPECT_EQ(adjusted.writers[0].transitions_rejected, 8u);
  ASSERT_EQ(adjusted.errors.size(), 1u);
  EXPECT_NE(adjusted.errors[0].find("stream 'synthetic' writer 'augment/0'"), std::string::npos) << adjusted.errors[0];
  EXPECT_NE(adjusted.errors[0].find("batch 2 rejected: dims obs 5 / action 3, the real stream's are 11 / 3"),
            std::string::npos)
      << adjusted.errors[0];
}

TEST(LearningCurve, TicksAreRoundAndThePngIsAnImage) {
  EXPECT_EQ(plot::nice_ticks(0, 100, 5), (std::vector<double>{0, 20, 40, 60, 80, 100}));
  EXPECT_EQ(plot::nice_ticks(0, 1e6, 5), (std::vector<double>{0, 2e5, 4e5, 6e5, 8e5, 1e6}));
  const std::string dir = make_log_dir(test_name());
  learn::draw_learning_curve(dir + "/curve.png", "td3bc on hopper", {{5000, 12.5}, {10000, 40}, {15000, -3}}, 640, 400);
  const cv::Mat image = cv::imread(dir + "/curve.png");
  EXPECT_EQ(image.cols, 640);
  EXPECT_EQ(image.rows, 400);
}

// The titles hipode-learn gives its curve (algorithm, task, data, name) are kept inside the image
// at its size: the main job's (deploy/pipelines/default.yaml) and an experiment's on files, whose
// paths make it the longest. Ink above the plotting area's top border is the title's.
TEST(LearningCurve, LongTitlesOfTheMainJobAndOfAnExperimentStayInsideTheImage) {
  const std::string dir = make_log_dir(test_name());
  const std::vector<std::string> titles = {
      "td3bc on hopper: real 'hopper-medium-replay-x0.2' + synthetic (share 0.1) (learn/td3bc-hipode)",
      "td3bc on hopper: data/hopper-medium-replay.hdf5 'hopper-medium-replay' + "
      "work/evidence/synthetic/hopper-medium-replay/hipode-a0.hdf5 (share 0.1) "
      "(experiment/evidence/learn/hopper-medium-replay/td3bc/hipode/s0)"};
  for (size_t i = 0; i < titles.size(); ++i) {
    const std::string png = dir + "/curve" + std::to_string(i) + ".png";
    learn::draw_learning_curve(png, titles[i], {{5000, 12.5}, {10000, 40}, {15000, 30}});
    const cv::Mat image = cv::imread(png);
    ASSERT_FALSE(image.empty());
    EXPECT_EQ(image.cols, 900);
    int border_row = -1;
    for (int y = 0; y < image.rows && border_row < 0; ++y) {
      int n = 0;
      for (int x = 0; x < image.cols; ++x) n += image.at<cv::Vec3b>(y, x) == cv::Vec3b(90, 90, 90);
      if (n > image.cols / 2) border_row = y;
    }
    ASSERT_GT(border_row, 0) << titles[i];
    int left = image.cols, right = -1, top = image.rows;
    for (int y = 0; y < border_row; ++y)
      for (int x = 0; x < image.cols; ++x) {
        const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
        if (p[0] < 200 || p[1] < 200 || p[2] < 200) left = std::min(left, x), right = std::max(right, x), top = std::min(top, y);
      }
    ASSERT_GE(right, 0) << "no title drawn: " << titles[i];
    EXPECT_GE(left, 4) << "cut at the left: " << titles[i];
    EXPECT_LE(right, image.cols - 5) << "cut at the right: " << titles[i];
    EXPECT_GE(top, 2) << "cut at the top: " << titles[i];
  }
}

TEST(D4rlScore, RandomIsZeroAndExpertIsHundred) {
  for (auto id : tasks::all_task_ids()) {
    const auto ref = tasks::d4rl_reference_returns(id);
    EXPECT_NEAR(tasks::d4rl_normalized_score(id, ref.random), 0.0, 1e-9);
    EXPECT_NEAR(tasks::d4rl_normalized_score(id, ref.expert), 100.0, 1e-9);
  }
  EXPECT_DOUBLE_EQ(tasks::d4rl_reference_returns(tasks::TaskId::kHopper).expert, 3234.3);
  EXPECT_DOUBLE_EQ(tasks::d4rl_reference_returns(tasks::TaskId::kHalfCheetah).random, -280.178953);
  EXPECT_DOUBLE_EQ(tasks::d4rl_reference_returns(tasks::TaskId::kWalker2d).expert, 4592.3);
}

// ---------------------------------------------------------------------------------------------
// Whole processes.

namespace {

// The run folder holds every file, each readable, and agrees with the JSON report.
void check_run_folder(const json& report, size_t evaluations) {
  const fs::path dir = report.value("run_dir", "");
  for (const char* f : {"config.json", "metrics.jsonl", "evaluations.csv", "learning_curve.png", "policy.ckpt", "streams.json"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  const json config = read_json(dir / "config.json");
  EXPECT_EQ(config.value("algo", ""), report.value("algo", "?"));
  EXPECT_TRUE(config.contains("algorithm_config"));
  EXPECT_EQ(read_json(dir / "streams.json").size(), report["streams"].size());
  std::ifstream csv(dir / "evaluations.csv");
  std::string line;
  size_t rows = 0;
  std::getline(csv, line);
  EXPECT_EQ(line, "step,return_mean,return_std,normalized,best_normalized,real_seen,synthetic_seen");
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, evaluations);
  std::ifstream metrics(dir / "metrics.jsonl");
  size_t eval_lines = 0;
  while (std::getline(metrics, line)) eval_lines += json::parse(line).value("kind", "") == "eval";
  EXPECT_EQ(eval_lines, evaluations);
  const cv::Mat png = cv::imread((dir / "learning_curve.png").string());
  EXPECT_FALSE(png.empty()) << "learning_curve.png is not an image";
  ASSERT_EQ(report["evaluations"].size(), evaluations);
  double best = -1e300;
  for (const auto& e : report["evaluations"]) {
    EXPECT_TRUE(std::isfinite(e.value("score", kNaN)));
    best = std::max(best, e.value("score", -1e300));
  }
  EXPECT_DOUBLE_EQ(report.value("best_score", kNaN), best);
  EXPECT_DOUBLE_EQ(report.value("last_score", kNaN), report["evaluations"].back().value("score", kNaN));
}

std::vector<std::string> learn_args(const std::string& vendor, int domain, const std::string& algo, const std::string& run_dir,
                                    int steps, int eval_every, int episodes) {
  return bus_args(vendor, domain) + std::vector<std::string>{"--algo", algo, "--run-dir", run_dir, "--steps",
                                                             std::to_string(steps), "--eval-every", std::to_string(eval_every),
                                                             "--eval-episodes", std::to_string(episodes), "--timeout", "60",
                                                             "--json"};
}

std::unique_ptr<Process> produce(const std::string& vendor, int domain, const std::string& file, const std::string& logs,
                                 const std::string& label, std::vector<std::string> extra = {}) {
  return std::make_unique<Process>(
      kProduce,
      bus_args(vendor, domain) + std::vector<std::string>{file, "--batch", "250", "--expect-readers", "1", "--linger", "60",
                                                          "--json"} +
          extra,
      logs, label);
}

// A participant of this test process on the learner's domain, to watch what it says on the bus.
std::unique_ptr<bus::Participant> test_participant(const std::string& vendor, int domain) {
  bus::BusConfig config = bus::BusConfig::from_environment();
  config.vendor = *bus::parse_vendor(vendor);
  config.domain_id = uint32_t(domain);
  config.participant_name = "learn-test";
  config.network = bus::Network::Loopback;
  return bus::make_participant(config);
}

// Waits (deadline scaled by time_scale()) until `component`'s ComponentStatus satisfies `ready`,
// or `process` exits; returns whether it did.
bool wait_for_status(bus::Reader<msg::ComponentStatus>& statuses, Process& process, const std::string& component,
                     const std::function<bool(const msg::ComponentStatus&)>& ready, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout * time_scale();
  std::vector<msg::ComponentStatus> seen;
  while (std::chrono::steady_clock::now() < deadline && process.running()) {
    statuses.wait(50ms);
    seen.clear();
    statuses.take(seen);
    for (const auto& st : seen)
      if (st.component_name == component && ready(st)) return true;
  }
  return false;
}

}  // namespace

struct VendorCase {
  std::string learner, producers;
  int domain;
};

void PrintTo(const VendorCase& c, std::ostream* os) {
  *os << c.producers << " producers -> " << c.learner << " learner (domain " << c.domain << ")";
}

class LearnVendors : public ::testing::TestWithParam<VendorCase> {};

// Real and synthetic streams from the other vendor; 300 TD3+BC steps, evaluated twice.
TEST_P(LearnVendors, Td3BcTrainsOnRealAndSyntheticStreams) {
  const VendorCase c = GetParam();
  const Sources& src = sources();
  const std::string logs = make_log_dir(test_name());
  // What the learner announces on the bus, read with the producers' vendor.
  auto participant = test_participant(c.producers, c.domain);
  auto learner_reports = participant->reader<msg::LearnerReport>(bus::kLearnerReportTopic, "status");
  auto statuses = participant->reader<msg::ComponentStatus>(bus::kStatusTopic, "status");
  std::vector<msg::LearnerReport> reports_seen;
  std::vector<msg::ComponentStatus> statuses_seen;
  // This test is the pipeline's one report reader and its one status reader (hipode-launch would
  // say so): the learner's last report and last status wait for this reader to match. Seeing the
  // writer from here does not mean the writer sees this reader yet: a Cyclone learner once ended
  // its 300 steps before its report writer had, and no report arrived; later, before its status
  // writer had, and no status arrived (the history of a Cyclone writer does not reach a Fast DDS
  // reader it matched late, common/bus/status.hpp).
  Process learner(kLearn,
                  learn_args(c.learner, c.domain, "td3bc", logs + "/run", 300, 150, 2) +
                      std::vector<std::string>{"--synthetic-stream", "synthetic", "--min-synthetic", "2000"},
                  logs, "learn", {"HIPODE_REPORT_READERS=1", "HIPODE_STATUS_READERS=1"});
  ASSERT_TRUE(learner.wait_for_line("ready", 60s)) << learner.stderr_text();
  // The learner trains in a few seconds; on a loaded machine a cross-vendor endpoint match can take
  // longer than that (a lost discovery message waits for the next heartbeat), and a reader matched
  // after the learner exited sees nothing. So the data flows only once both readers matched.
  for (const auto deadline = std::chrono::steady_clock::now() + 30s * hipode::testing::time_scale();
       (learner_reports.matched_writers() == 0 || statuses.matched_writers() == 0) &&
       std::chrono::steady_clock::now() < deadline;)
    std::this_thread::sleep_for(20ms);
  ASSERT_EQ(learner_reports.matched_writers(), 1u) << "the learner's report writer never matched";
  ASSERT_EQ(statuses.matched_writers(), 1u) << "the learner's status writer never matched";
  auto real = produce(c.producers, c.domain, src.real, logs, "produce-real", {"--wait-readers", "1"});
  auto synthetic = produce(c.producers, c.domain, src.synthetic, logs, "produce-synthetic",
                           {"--wait-readers", "1", "--stream", "synthetic", "--origin", "synthetic", "--generator-id",
                            "test/recorded", "--name", "augment/0"});
  std::optional<int> rc;
  for (const auto deadline = std::chrono::steady_clock::now() + 90s * hipode::testing::time_scale(); !rc && std::chrono::steady_clock::now() < deadline;) {
    rc = learner.wait(50ms);
    learner_reports.take(reports_seen);
    statuses.take(statuses_seen);
  }
  ASSERT_TRUE(rc.has_value()) << "hipode-learn hung";
  EXPECT_EQ(*rc, 0) << learner.stderr_text();
  EXPECT_EQ(real->wait(30s).value_or(-1), 0) << real->stderr_text();
  EXPECT_EQ(synthetic->wait(30s).value_or(-1), 0) << synthetic->stderr_text();
  // The final status was acknowledged by this reader before the learner exited
  // (StatusPublisher waits for that); give the local delivery a moment all the same.
  auto final_status_seen = [&] {
    for (const auto& st : statuses_seen)
      if (st.component_name == "learn/td3bc" && st.state != msg::ComponentState::Running &&
          st.state != msg::ComponentState::Starting)
        return true;
    return false;
  };
  for (const auto deadline = std::chrono::steady_clock::now() + 2s * hipode::testing::time_scale();
       !final_status_seen() && std::chrono::steady_clock::now() < deadline;) {
    statuses.wait(50ms);
    statuses.take(statuses_seen);
  }
  learner_reports.take(reports_seen);
  statuses.take(statuses_seen);
  ASSERT_FALSE(reports_seen.empty()) << "no LearnerReport on " << bus::kLearnerReportTopic;
  const msg::LearnerReport& last_report = reports_seen.back();
  EXPECT_EQ(last_report.learner, "learn/td3bc");
  EXPECT_EQ(last_report.algorithm, "td3bc");
  EXPECT_EQ(last_report.step, 300u);
  EXPECT_EQ(last_report.real_seen, 5000u);
  EXPECT_EQ(last_report.synthetic_seen, 2000u);
  EXPECT_FALSE(last_report.metric_names.empty());
  EXPECT_EQ(last_report.metric_names.size(), last_report.metric_values.size());
  std::optional<msg::ComponentStatus> last_status;
  for (const auto& st : statuses_seen)
    if (st.component_name == "learn/td3bc") last_status = st;
  ASSERT_TRUE(last_status) << "no ComponentStatus of learn/td3bc";
  EXPECT_EQ(last_status->state, msg::ComponentState::Done) << last_status->detail;
  EXPECT_EQ(last_status->role, "consumer");
  EXPECT_EQ(last_status->items_out, 300u);
  EXPECT_EQ(last_status->items_in, 7000u);
  const json report = last_json(learner), sent_real = last_json(*real), sent_synthetic = last_json(*synthetic);
  EXPECT_TRUE(report.value("complete", false));
  EXPECT_EQ(report.value("real_received", 0), sent_real.value("transitions", -1));
  EXPECT_EQ(report.value("synthetic_received", 0), sent_synthetic.value("transitions", -1));
  EXPECT_EQ(report.value("real_received", 0), 5000);
  EXPECT_EQ(report.value("synthetic_received", 0), 2000);
  EXPECT_EQ(report.value("steps", 0), 300);
  EXPECT_EQ(report.value("vendor", ""), c.learner);
  EXPECT_GT(report.value("steps_per_s", 0.0), 0.0);
  // From its first batch to both streams done (hipode-bench-pipeline reads it).
  ASSERT_TRUE(report["receive_seconds"].is_number()) << report.dump();
  EXPECT_GT(report["receive_seconds"].get<double>(), 0.0);
  ASSERT_EQ(report["streams"].size(), 2u);
  EXPECT_EQ(report["streams"][1].value("stream", ""), "synthetic");
  EXPECT_TRUE(report["streams"][1].value("complete", false));
  check_run_folder(report, 2);
  EXPECT_EQ(report["evaluations"][0].value("step", 0), 150);
  EXPECT_EQ(report["evaluations"][1].value("step", 0), 300);
  const json config = read_json(logs + "/run/config.json");
  EXPECT_EQ(config.value("task", ""), "hopper");
  EXPECT_NE(config.value("normalizer", "").find("description"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Pairs, LearnVendors,
                         ::testing::Values(VendorCase{"fastdds", "cyclone", 160}, VendorCase{"cyclone", "fastdds", 161}),
                         [](const ::testing::TestParamInfo<VendorCase>& info) {
                           return info.param.learner + "_learner_" + info.param.producers + "_producers";
                         });

// A learner's last report waits for the pipeline's report readers (HIPODE_REPORT_READERS, which
// hipode-launch sets to 1 when it started a dashboard), so a reader that joins only after the
// training ended still gets it: the topic is transient-local. The reader here joins once the
// learner, trained, says it waits for one; without the wait it would exit with nobody told.
class LearnReports : public ::testing::TestWithParam<VendorCase> {};

TEST_P(LearnReports, TheLastReportWaitsForThePipelinesReportReaders) {
  const VendorCase c = GetParam();
  const std::string logs = make_log_dir(test_name());
  auto real = produce(c.producers, c.domain, sources().real, logs, "produce-real");
  Process learner(kLearn, learn_args(c.learner, c.domain, "td3bc", logs + "/run", 100, 100, 1), logs, "learn",
                  {"HIPODE_REPORT_READERS=1"});
  const auto deadline = std::chrono::steady_clock::now() + 90s * hipode::testing::time_scale();
  const std::string waiting = "waiting up to 10 s for 1 of 1 report readers";
  while (learner.stderr_text().find(waiting) == std::string::npos && std::chrono::steady_clock::now() < deadline &&
         !learner.poll())
    std::this_thread::sleep_for(20ms);
  ASSERT_NE(learner.stderr_text().find(waiting), std::string::npos) << learner.stderr_text();
  EXPECT_NE(learner.stderr_text().find("step 100:"), std::string::npos) << "trained before it waits";
  auto participant = test_participant(c.producers, c.domain);
  auto reports = participant->reader<msg::LearnerReport>(bus::kLearnerReportTopic, "status");
  std::vector<msg::LearnerReport> seen;
  std::optional<int> rc;
  for (const auto until = std::chrono::steady_clock::now() + 60s * hipode::testing::time_scale();
       !rc && std::chrono::steady_clock::now() < until;) {
    rc = learner.wait(50ms);
    reports.take(seen);
  }
  ASSERT_TRUE(rc.has_value()) << "hipode-learn hung";
  EXPECT_EQ(*rc, 0) << learner.stderr_text();
  for (const auto until = std::chrono::steady_clock::now() + 2s; seen.empty() && std::chrono::steady_clock::now() < until;) {
    reports.wait(50ms);
    reports.take(seen);
  }
  ASSERT_FALSE(seen.empty()) << "the late reader got no report";
  EXPECT_EQ(seen.back().step, 100u);
  EXPECT_EQ(seen.back().learner, "learn/td3bc");
  EXPECT_EQ(real->wait(30s).value_or(-1), 0) << real->stderr_text();
}

// The reader (and the producer) of the other vendor.
INSTANTIATE_TEST_SUITE_P(Pairs, LearnReports,
                         ::testing::Values(VendorCase{"cyclone", "fastdds", 172}, VendorCase{"fastdds", "cyclone", 173}),
                         [](const ::testing::TestParamInfo<VendorCase>& info) {
                           return info.param.learner + "_learner_" + info.param.producers + "_reader";
                         });

// A learner started after the producer published everything still gets the whole stream (the
// producer's transient-local history and replay).
TEST(LateLearner, ReceivesTheWholeStreamPublishedBeforeItStarted) {
  const std::string logs = make_log_dir(test_name());
  auto real = produce("cyclone", 162, sources().real, logs, "produce-real");
  ASSERT_TRUE(real->wait_for_line("published", 30s)) << real->stderr_text();
  Process learner(kLearn, learn_args("fastdds", 162, "td3bc", logs + "/run", 50, 50, 1), logs, "learn");
  const auto rc = learner.wait(90s);
  ASSERT_TRUE(rc.has_value()) << "hipode-learn hung";
  EXPECT_EQ(*rc, 0) << learner.stderr_text();
  EXPECT_EQ(real->wait(30s).value_or(-1), 0) << real->stderr_text();
  const json report = last_json(learner);
  EXPECT_EQ(report.value("real_received", 0), 5000);
  EXPECT_EQ(report.value("synthetic_received", -1), 0);
  check_run_folder(report, 1);
}

// --min-real N starts training before the stream is complete; the replay keeps growing while the
// learner trains, and whatever is left arrives in the drain after the last step. This test is the
// producer, so the order is not left to the machine's speed (a stream paced at 5 batches/s raced
// the first evaluation under load): 4 batches (the 1000 of --min-real), then the other 16 only once
// the learner reported an evaluation. A learner that waited for the whole stream never evaluates.
TEST(LearnWhileReceiving, StartsAtMinRealAndKeepsReceivingWhileTraining) {
  const std::string logs = make_log_dir(test_name());
  const data::Dataset dataset = data::read_d4rl(sources().real);
  const streaming::ShardPlan plan = streaming::plan_shard(dataset, 0, 1);
  msg::DatasetDescription description = streaming::describe_dataset(dataset, "real", 1);
  description.task = "hopper";
  description.dataset = "hopper-random-5000";
  auto participant = test_participant("cyclone", 168);
  auto learner_reports = participant->reader<msg::LearnerReport>(bus::kLearnerReportTopic, "status");
  Process learner(kLearn,
                  learn_args("fastdds", 168, "td3bc", logs + "/run", 1000, 100, 1) +
                      std::vector<std::string>{"--min-real", "1000", "--poll-every", "5"},
                  logs, "learn");
  hipode::testing::DumpOnFailure dump{&learner};
  ASSERT_TRUE(learner.wait_for_line("ready", 60s)) << learner.stderr_text();
  bus::StreamWriterOptions options;
  options.writer_name = "produce/shard0";
  options.obs_dim = description.obs_dim;
  options.action_dim = description.action_dim;
  options.regenerate = [&](uint64_t first, uint32_t count, msg::TransitionBatch& batch) {
    streaming::fill_batch(dataset, plan, first, count, batch);
    return true;
  };
  bus::StreamWriter writer(*participant, options);
  writer.describe(description);
  ASSERT_TRUE(writer.wait_for_matched_readers(1, 20s * time_scale()));
  constexpr uint32_t kBatch = 250;
  auto publish = [&](uint64_t from, uint64_t to) {
    for (uint64_t b = from; b < to; ++b) {
      msg::TransitionBatch batch = writer.recycled_batch();
      streaming::fill_batch(dataset, plan, b * kBatch, kBatch, batch);
      writer.publish(std::move(batch));
    }
  };
  publish(0, 4);
  std::vector<msg::LearnerReport> reports;
  for (const auto deadline = std::chrono::steady_clock::now() + 60s * time_scale();
       reports.empty() && learner.running() && std::chrono::steady_clock::now() < deadline;) {
    learner_reports.wait(50ms);
    learner_reports.take(reports);
  }
  ASSERT_FALSE(reports.empty()) << "no evaluation on the first 1000 of 5000 transitions";
  EXPECT_EQ(reports.front().real_seen, 1000u);
  publish(4, 20);
  writer.finish();
  EXPECT_EQ(writer.wait_for_complete_readers(1, 60s * time_scale()), 1u);
  const auto rc = learner.wait(90s);
  ASSERT_TRUE(rc.has_value()) << "hipode-learn hung";
  EXPECT_EQ(*rc, 0) << learner.stderr_text();
  const json report = last_json(learner);
  EXPECT_EQ(report.value("real_received", 0), 5000);
  check_run_folder(report, 10);
  // The replay size at each evaluation, from evaluations.csv.
  std::ifstream csv(logs + "/run/evaluations.csv");
  std::string line;
  std::getline(csv, line);
  std::vector<long> real_seen;
  while (std::getline(csv, line)) {
    std::vector<std::string> fields;
    std::stringstream fs_line(line);
    for (std::string f; std::getline(fs_line, f, ',');) fields.push_back(f);
    ASSERT_EQ(fields.size(), 7u) << line;
    real_seen.push_back(std::stol(fields[5]));
  }
  ASSERT_EQ(real_seen.size(), 10u);
  EXPECT_EQ(real_seen.front(), 1000) << "training did not start at --min-real";
  // The other 16 batches went out at the first evaluation (step 100), 900 steps before the end.
  EXPECT_GT(real_seen.back(), 1000) << "nothing arrived while training";
  EXPECT_TRUE(std::is_sorted(real_seen.begin(), real_seen.end()));
}

// A producer killed mid-stream: with --min-real 0 the learner waits until the writer is lost,
// trains on what arrived and exits 1 with the stream reported incomplete.
TEST(LearnLostWriter, TrainsOnWhatArrivedAndExits1) {
  const std::string logs = make_log_dir(test_name());
  auto participant = test_participant("cyclone", 169);
  auto statuses = participant->reader<msg::ComponentStatus>(bus::kStatusTopic, "status");
  Process learner(kLearn,
                  learn_args("cyclone", 169, "td3bc", logs + "/run", 50, 50, 1) +
                      std::vector<std::string>{"--writer-timeout", "2"},
                  logs, "learn");
  ASSERT_TRUE(learner.wait_for_line("ready", 60s)) << learner.stderr_text();
  // 79 batches at 10/s: about 8 s of stream, killed as soon as the learner has some of it (a
  // fixed 800 ms wait raced delivery under load).
  Process real(kProduce,
               bus_args("fastdds", 169) + std::vector<std::string>{sources().real, "--batch", "64", "--rate", "10",
                                                                   "--wait-readers", "1"},
               logs, "produce-real");
  hipode::testing::DumpOnFailure dump{&learner, &real};
  ASSERT_TRUE(wait_for_status(statuses, learner, "learn/td3bc", [](const msg::ComponentStatus& st) { return st.items_in > 0; },
                              30s))
      << "the learner received nothing";
  real.kill(SIGKILL);
  const auto rc = learner.wait(60s);
  ASSERT_TRUE(rc.has_value()) << "hipode-learn hung after its writer was killed";
  EXPECT_EQ(*rc, 1) << learner.stderr_text();
  const json report = last_json(learner);
  EXPECT_FALSE(report.value("complete", true));
  EXPECT_GT(report.value("real_received", 0), 0);
  EXPECT_LT(report.value("real_received", 5000), 5000);
  EXPECT_EQ(report.value("steps", 0), 50);
  ASSERT_EQ(report["streams"].size(), 1u);
  EXPECT_FALSE(report["streams"][0].value("complete", true));
  EXPECT_EQ(report["streams"][0]["writers"][0].value("state", ""), "lost");
  check_run_folder(report, 1);
}

// IQL and CQL: short runs, real data only (CQL does about 10 steps/s).
TEST(LearnAlgorithms, IqlAndCqlRunShortJobs) {
  const std::string logs = make_log_dir(test_name());
  struct Job {
    std::string algo;
    int steps, eval_every, domain;
  };
  for (const Job& job : {Job{"iql", 200, 100, 163}, Job{"cql", 30, 30, 164}}) {
    SCOPED_TRACE(job.algo);
    Process learner(kLearn, learn_args("cyclone", job.domain, job.algo, logs + "/" + job.algo, job.steps, job.eval_every, 1),
                    logs, "learn-" + job.algo);
    ASSERT_TRUE(learner.wait_for_line("ready", 60s)) << learner.stderr_text();
    auto real = produce("fastdds", job.domain, sources().real, logs, "produce-" + job.algo, {"--wait-readers", "1"});
    const auto rc = learner.wait(90s);
    ASSERT_TRUE(rc.has_value()) << "hipode-learn hung";
    EXPECT_EQ(*rc, 0) << learner.stderr_text();
    EXPECT_EQ(real->wait(30s).value_or(-1), 0) << real->stderr_text();
    const json report = last_json(learner);
    EXPECT_EQ(report.value("algo", ""), job.algo);
    EXPECT_EQ(report.value("steps", 0), job.steps);
    EXPECT_EQ(report.value("real_received", 0), 5000);
    check_run_folder(report, size_t(job.steps / job.eval_every));
    EXPECT_EQ(read_json(logs + "/" + job.algo + "/config.json")["algorithm_config"].size() > 5, true);
  }
}

// A synthetic stream of other dims is rejected by name; the learner trains on the real data and
// exits 1 because a stream had rejected batches.
TEST(LearnBadInput, SyntheticStreamOfOtherDimsIsRejectedAndTrainingGoesOn) {
  const std::string logs = make_log_dir(test_name());
  Process learner(kLearn,
                  learn_args("fastdds", 165, "td3bc", logs + "/run", 40, 40, 1) +
                      std::vector<std::string>{"--synthetic-stream", "synthetic", "--min-synthetic", "1"},
                  logs, "learn");
  ASSERT_TRUE(learner.wait_for_line("ready", 60s)) << learner.stderr_text();
  auto real = produce("cyclone", 165, sources().real, logs, "produce-real", {"--wait-readers", "1"});
  Process pattern(kSendPattern,
                  bus_args("cyclone", 165) + std::vector<std::string>{"--stream", "synthetic", "--name", "augment/bad",
                                                                      "--obs-dim", "5", "--action-dim", "3",
                                                                      "--transitions", "512", "--batch", "256",
                                                                      "--wait-readers", "1", "--expect-readers", "1",
                                                                      "--linger", "30"},
                  logs, "send-pattern");
  const auto rc = learner.wait(90s);
  ASSERT_TRUE(rc.has_value()) << "hipode-learn hung";
  EXPECT_EQ(*rc, 1) << learner.stderr_text();
  const json report = last_json(learner);
  EXPECT_EQ(report.value("real_received", 0), 5000);
  EXPECT_EQ(report.value("synthetic_received", -1), 0);
  EXPECT_EQ(report.value("steps", 0), 40);
  EXPECT_FALSE(report.value("complete", true));
  ASSERT_EQ(report["streams"].size(), 2u);
  EXPECT_EQ(report["streams"][1].value("batches_rejected", 0), 2);
  EXPECT_EQ(report["streams"][1].value("transitions_rejected", 0), 512);
  const std::string err = learner.stderr_text();
  EXPECT_NE(err.find("stream 'synthetic' writer 'augment/bad'"), std::string::npos) << err;
  EXPECT_NE(err.find("rejected: dims obs 5 / action 3, the real stream's are 11 / 3"), std::string::npos) << err;
  check_run_folder(report, 1);
  real->wait(30s);
  pattern.wait(30s);
}

// SIGTERM while training: the run folder is written with what it has (an evaluation at the step
// it stopped, the policy), exit 1, quickly.
TEST(LearnSignals, SigtermStopsTrainingAndWritesTheRunFolder) {
  const std::string logs = make_log_dir(test_name());
  auto participant = test_participant("cyclone", 166);
  auto statuses = participant->reader<msg::ComponentStatus>(bus::kStatusTopic, "status");
  Process learner(kLearn, learn_args("cyclone", 166, "td3bc", logs + "/run", 1000000, 100000, 1), logs, "learn");
  ASSERT_TRUE(learner.wait_for_line("ready", 60s)) << learner.stderr_text();
  auto real = produce("fastdds", 166, sources().real, logs, "produce-real", {"--wait-readers", "1"});
  hipode::testing::DumpOnFailure dump{&learner, real.get()};
  ASSERT_TRUE(learner.wait_for_line("training", 60s)) << learner.stderr_text();
  // Stopped once it has trained (its status counts steps), not after a fixed time.
  ASSERT_TRUE(wait_for_status(statuses, learner, "learn/td3bc", [](const msg::ComponentStatus& st) { return st.items_out > 0; },
                              30s))
      << "no training step reported";
  learner.kill(SIGTERM);
  const auto start = std::chrono::steady_clock::now();
  const auto rc = learner.wait(20s);
  ASSERT_TRUE(rc.has_value()) << "hipode-learn hung after SIGTERM";
  EXPECT_LT(std::chrono::steady_clock::now() - start, 10s * time_scale());
  EXPECT_EQ(*rc, 1) << learner.stderr_text();
  const json report = last_json(learner);
  EXPECT_TRUE(report.value("interrupted", false));
  EXPECT_GT(report.value("steps", 0), 0);
  EXPECT_LT(report.value("steps", 0), 1000000);
  check_run_folder(report, 1);
  EXPECT_EQ(report["evaluations"][0].value("step", -1), report.value("steps", 0));
  real->wait(30s);
}

TEST(LearnErrors, NothingArrivingBeforeTheTimeoutAndBadOptionsExit2) {
  const std::string logs = make_log_dir(test_name());
  Process idle(kLearn, bus_args("fastdds", 167) + std::vector<std::string>{"--algo", "td3bc", "--run-dir", logs + "/run",
                                                                           "--timeout", "2", "--json"},
               logs, "idle");
  Process bad_algo(kLearn, {"--algo", "dqn"}, logs, "bad-algo");
  Process bad_share(kLearn, {"--algo", "iql", "--synthetic-share", "1.5"}, logs, "bad-share");
  Process twice(kLearn, bus_args("fastdds", 167) + std::vector<std::string>{"--algo", "iql", "--synthetic-stream", "real"},
                logs, "twice");
  EXPECT_EQ(bad_algo.wait(20s).value_or(-1), 2);
  EXPECT_EQ(bad_share.wait(20s).value_or(-1), 2);
  EXPECT_EQ(twice.wait(20s).value_or(-1), 2);
  EXPECT_NE(twice.stderr_text().find("stream 'real' given twice"), std::string::npos) << twice.stderr_text();
  EXPECT_EQ(idle.wait(30s).value_or(-1), 2) << idle.stderr_text();
  EXPECT_NE(idle.stderr_text().find("no transition arrived on stream 'real' within 2 s"), std::string::npos)
      << idle.stderr_text();
  EXPECT_FALSE(last_json(idle).value("complete", true));
  Process help(kLearn, {"--help"}, logs, "help");
  EXPECT_EQ(help.wait(20s).value_or(-1), 0);
  for (const char* option : {"--algo", "--synthetic-stream", "--synthetic-share", "--min-real", "--eval-every", "--run-dir"})
    EXPECT_NE(help.stdout_text().find(option), std::string::npos) << option;
}

// ---------------------------------------------------------------------------------------------
// The stage as a library class (learn::LearnerStage), in this process: what hipode-learn runs.

TEST(LearnerStageInProcess, OnFilesTrainsEvaluatesAndWritesItsRunFolder) {
  const std::string logs = make_log_dir(test_name());
  learn::LearnerStageConfig c;
  c.real_file = sources().real;
  c.synthetic_files = {sources().synthetic};
  c.training.algorithm = learn::Algorithm::Td3Bc;
  c.training.steps = 100;
  c.training.eval_every = 50;
  c.training.eval_episodes = 1;
  c.training.run_dir = logs + "/run";
  ASSERT_EQ(c.resolve(), "");
  EXPECT_EQ(c.name, "learn/td3bc");
  learn::LearnerStage stage(c, nullptr);
  std::atomic<bool> stop{false};
  bool training_started = false;
  const learn::LearnerStageResult result = stage.run(stop, [&] { training_started = true; });
  EXPECT_EQ(result.exit_code, 0) << result.report.dump(2);
  EXPECT_TRUE(training_started);
  EXPECT_EQ(result.report.value("steps", 0), 100);
  EXPECT_EQ(result.report.value("real_received", 0), 5000);
  EXPECT_EQ(result.report.value("synthetic_received", 0), 2000);
  EXPECT_TRUE(result.report.value("canonical_order", false));
  EXPECT_EQ(result.report.value("task", ""), "hopper");
  EXPECT_EQ(result.report["evaluations"].size(), 2u);
  for (const char* file : {"config.json", "streams.json", "evaluations.csv", "metrics.jsonl", "learning_curve.png",
                           "checkpoint.ckpt", "policy.ckpt"})
    EXPECT_TRUE(fs::exists(logs + "/run/" + file)) << file;
}

TEST(LearnerStageInProcess, ConfigurationsThatCannotRunAreRefusedBeforeAnythingStarts) {
  learn::LearnerStageConfig c;
  c.real_file = "real.hdf5";
  c.synthetic_streams = {"synthetic"};
  EXPECT_NE(c.resolve().find("--synthetic-file, not --synthetic-stream"), std::string::npos);
  learn::LearnerStageConfig twice;
  twice.synthetic_streams = {"synthetic", "real"};
  EXPECT_EQ(twice.resolve(), "stream 'real' given twice (--real-stream / --synthetic-stream)");
  learn::LearnerStageConfig real_only;
  ASSERT_EQ(real_only.resolve(), "");
  EXPECT_EQ(real_only.synthetic_share, 0.0) << "no synthetic data: no synthetic share";
  EXPECT_EQ(real_only.training.run_dir, fs::path("runs/learn/td3bc"));
}

// The whole of `dataset` as the real stream of a hopper task, one writer, waiting for `readers`
// to match and then to have it all (at most `linger`).
streaming::PublishSummary publish_hopper(bus::Participant& participant, const data::Dataset& dataset, uint32_t batch,
                                         uint32_t readers, std::chrono::duration<double> linger) {
  msg::DatasetDescription description = streaming::describe_dataset(dataset, "real", 1);
  description.task = "hopper";
  streaming::PublishOptions options;
  options.batch = batch;
  options.wait_readers = readers;
  options.expect_readers = readers;
  options.linger = std::chrono::duration_cast<std::chrono::milliseconds>(linger);
  return streaming::publish_dataset(participant, dataset, streaming::plan_shard(dataset, 0, 1), description, options);
}

// A producer and the learner stage in one process: the same accounting as between processes,
// over DDS (two vendors) and over the in-process bus.
void producer_and_learner_in_one_process(const std::string& producer_vendor, const std::string& learner_vendor) {
  const std::string logs = make_log_dir(test_name());
  const data::Dataset dataset = data::read_d4rl(sources().real);
  auto producer_side = test_participant(producer_vendor, 170);
  auto learner_side = test_participant(learner_vendor, 170);
  learn::LearnerStageConfig c;
  c.name = "learn/in-process";
  c.training.steps = 60;
  c.training.eval_every = 60;
  c.training.eval_episodes = 1;
  c.training.run_dir = logs + "/run";
  c.timeout_s = 60 * time_scale();
  ASSERT_EQ(c.resolve(), "");
  learn::LearnerStage stage(c, learner_side.get());
  std::thread producer([&] {
    const streaming::PublishSummary s = publish_hopper(*producer_side, dataset, 250, 1, 60s);
    EXPECT_EQ(s.complete_readers, 1u) << s.readers;
  });
  std::atomic<bool> stop{false};
  const learn::LearnerStageResult result = stage.run(stop);
  producer.join();
  EXPECT_EQ(result.exit_code, 0) << result.report.dump(2);
  EXPECT_EQ(result.report.value("real_received", 0), 5000);
  EXPECT_EQ(result.report.value("input", ""), "bus");
  ASSERT_EQ(result.report["streams"].size(), 1u);
  EXPECT_TRUE(result.report["streams"][0].value("complete", false)) << result.report["streams"].dump(2);
}

TEST(LearnerStageInProcess, OnTheBusBesideItsProducerInTheSameProcess) {
  producer_and_learner_in_one_process("cyclone", "fastdds");
}

TEST(LearnerStageInProcess, OnTheInProcessBusBesideItsProducer) {
  producer_and_learner_in_one_process("inprocess", "inprocess");
}

// The whole pipeline as library classes in one process, each stage with its own participant of the
// in-process bus as it would have its own process: a producer, an augmenter shard (HIPODE) and a
// learner on real + synthetic, every stream accounted for as over DDS.
TEST(PipelineInOneProcess, ProducerAugmenterAndLearnerAsClassesOnTheInProcessBus) {
  const std::string logs = make_log_dir(test_name());
  const data::Dataset dataset = data::read_d4rl(sources().real);
  auto producer_side = test_participant("inprocess", 171);
  auto augmenter_side = test_participant("inprocess", 171);
  auto learner_side = test_participant("inprocess", 171);

  augment::AugmenterStageConfig a;
  a.run_dir = logs + "/augment";
  a.options.train_steps = 100;
  a.options.batch_size = 128;
  a.options.settings = {{"cvae-hidden", "64,64"},   {"value-hidden", "64,64"},  {"inverse-hidden", "64,64"},
                        {"forward-hidden", "64,64"}, {"reward-hidden", "64,64"}, {"forward-members", "2"}};
  a.expect_readers = 1;
  a.input_timeout_s = 60 * time_scale();
  ASSERT_EQ(a.resolve(), "");
  learn::LearnerStageConfig l;
  l.name = "learn/one-process";
  l.synthetic_streams = {"synthetic"};
  l.synthetic_share = 0.1;
  l.training.steps = 60;
  l.training.eval_every = 60;
  l.training.eval_episodes = 1;
  l.training.run_dir = logs + "/learn";
  l.timeout_s = 120 * time_scale();
  ASSERT_EQ(l.resolve(), "");

  augment::AugmenterStage augmenter(a, augmenter_side.get());
  learn::LearnerStage learner(l, learner_side.get());
  std::atomic<bool> stop{false};
  augment::AugmenterStageResult augmented;
  std::thread augmenter_thread([&] { augmented = augmenter.run(stop); });
  std::thread producer([&] {
    const streaming::PublishSummary s = publish_hopper(*producer_side, dataset, 250, 2, 120s * time_scale());
    EXPECT_EQ(s.complete_readers, 2u) << s.readers;
  });
  const learn::LearnerStageResult learned = learner.run(stop);
  producer.join();
  augmenter_thread.join();

  ASSERT_EQ(augmented.exit_code, 0) << augmented.diagnostics.dump(2);
  EXPECT_EQ(augmented.diagnostics.value("vendor", ""), "inprocess");
  EXPECT_EQ(augmented.diagnostics.value("real_received", 0), 5000);
  EXPECT_EQ(augmented.diagnostics.value("complete_readers", 0), 1);
  const uint64_t synthetic = augmented.diagnostics.value("synthetic_published", uint64_t(0));
  EXPECT_GT(synthetic, 0u);
  ASSERT_EQ(learned.exit_code, 0) << learned.report.dump(2);
  EXPECT_EQ(learned.report.value("real_received", 0), 5000);
  EXPECT_EQ(learned.report.value("synthetic_received", uint64_t(0)), synthetic);
  ASSERT_EQ(learned.report["streams"].size(), 2u);
  for (const auto& stream : learned.report["streams"])
    EXPECT_TRUE(stream.value("complete", false)) << learned.report["streams"].dump(2);
}

// A shard still training is on its output stream already (its heartbeats), so a reader that has
// another shard's whole stream, and saw that shard leave, waits for it past its writer timeout
// instead of ending with half the synthetic data (the failure of Hosts.PipelineOverLossyLinks,
// docs/bus.md, "Accounted streams").
TEST(PipelineInOneProcess, AShardStillTrainingKeepsItsReadersWaitingPastTheirWriterTimeout) {
  const std::string logs = make_log_dir(test_name());
  const data::Dataset dataset = data::read_d4rl(sources().real);
  auto producer_side = test_participant("inprocess", 174);
  auto reader_side = test_participant("inprocess", 174);
  std::vector<std::unique_ptr<bus::Participant>> shard_sides;
  std::vector<std::unique_ptr<augment::AugmenterStage>> shards;
  for (uint32_t k = 0; k < 2; ++k) {
    augment::AugmenterStageConfig a;
    a.shard = k;
    a.shards = 2;
    a.run_dir = logs + "/augment" + std::to_string(k);
    a.options.train_steps = k == 0 ? 20 : 3000;  // shard 1 trains for several seconds
    a.options.batch_size = 64;
    a.options.settings = {{"cvae-hidden", "32"}, {"value-hidden", "32"},  {"inverse-hidden", "32"},
                          {"forward-hidden", "32"}, {"reward-hidden", "32"}, {"forward-members", "1"}};
    a.expect_readers = 1;  // shard 0 leaves once the reader has its stream
    a.linger_s = 60 * time_scale();
    a.input_timeout_s = 60 * time_scale();
    ASSERT_EQ(a.resolve(), "");
    shard_sides.push_back(test_participant("inprocess", 174));
    shards.push_back(std::make_unique<augment::AugmenterStage>(a, shard_sides.back().get()));
  }
  bus::StreamReaderOptions ro;
  ro.stream = "synthetic";
  ro.reader_name = "watcher";
  ro.writer_timeout = std::chrono::milliseconds(1000);
  bus::StreamReader reader(*reader_side, ro);
  std::atomic<bool> stop{false};
  std::vector<augment::AugmenterStageResult> results(2);
  std::vector<std::thread> threads;
  for (size_t k = 0; k < 2; ++k) threads.emplace_back([&, k] { results[k] = shards[k]->run(stop); });
  std::thread producer([&] { publish_hopper(*producer_side, dataset, 500, 2, 60s * time_scale()); });
  std::vector<msg::TransitionBatch> got;
  bool done_early = false;
  const auto deadline = std::chrono::steady_clock::now() + 120s * time_scale();
  while (!reader.done() && std::chrono::steady_clock::now() < deadline) {
    reader.poll(got, 20ms);
    // Shard 0 is complete and gone while shard 1 has not published a batch: the reader waits.
    const bus::StreamReport r = reader.report();
    if (reader.done() && r.writers.size() < 2) done_early = true;
  }
  producer.join();
  for (auto& t : threads) t.join();
  EXPECT_FALSE(done_early) << "the reader ended before the training shard published";
  ASSERT_EQ(results[0].exit_code, 0) << results[0].diagnostics.dump(2);
  ASSERT_EQ(results[1].exit_code, 0) << results[1].diagnostics.dump(2);
  const bus::StreamReport r = reader.report();
  EXPECT_TRUE(r.complete) << r.to_json().dump(2);
  EXPECT_EQ(r.writers.size(), 2u);
  EXPECT_EQ(r.transitions_accepted, results[0].diagnostics.value("synthetic_published", uint64_t(0)) +
                                        results[1].diagnostics.value("synthetic_published", uint64_t(0)));
}

