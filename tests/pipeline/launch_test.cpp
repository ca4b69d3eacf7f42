// hipode-launch as a whole process on tests/pipeline/pipelines/produce-record.yaml (hipode-produce
// on Fast DDS, two hipode-record on Cyclone DDS, the dataset made by hipode-collect): a run to
// completion with its summary, a stage that fails, a stage killed while running, SIGINT to the
// launcher, --timeout, --dry-run, bad descriptions, the progress table from stages' status on
// the bus, the progress table redrawn in place (--progress tty), a producer restarted mid-stream.
// DDS domains 190..200, 210..215, 118..122, one per test.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "bus/bus.hpp"
#include "bus/status.hpp"
#include "bus/stream.hpp"
#include "data/d4rl_hdf5.hpp"
#include "support/process.hpp"
#include "support/progress_output.hpp"

using hipode::testing::make_log_dir;
using hipode::testing::Process;
using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

const std::string kLaunch = std::string(HIPODE_BIN_DIR) + "/hipode-launch";
const std::string kPipeline = std::string(HIPODE_SOURCE_DIR) + "/tests/pipeline/pipelines/produce-record.yaml";

std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(info->test_suite_name()) + "." + info->name();
}

// A description's own `timeout` (seconds) for this build: longer in sanitized ones (time_scale).
std::string scaled(int seconds) { return std::to_string(seconds * hipode::testing::time_scale()); }

std::vector<std::string> launch_args(const std::string& run_dir, int domain, std::vector<std::string> more = {}) {
  std::vector<std::string> args{kPipeline, "--run-dir", run_dir, "--set", "domain=" + std::to_string(domain),
                                "--progress-every", "1"};
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    ADD_FAILURE() << "no " << path;
    return json::object();
  }
  return json::parse(in);
}

const json& stage(const json& summary, const std::string& name) {
  static const json none = json::object();
  for (const json& s : summary.at("stages"))
    if (s.at("name") == name) return s;
  ADD_FAILURE() << "no stage " << name << " in the summary";
  return none;
}

bool alive(int pid) { return ::kill(pid, 0) == 0 || errno != ESRCH; }

// Every stage the launcher started has ended (no child left running).
void expect_no_stage_running(const json& summary) {
  for (const json& s : summary.at("stages"))
    if (s.at("pid").is_number()) {
      EXPECT_FALSE(alive(s.at("pid").get<int>())) << s.at("name") << " still running";
    }
}

// The pid the launcher printed for `stage` ("started <stage> (pid N, ...").
int started_pid(const Process& launcher, const std::string& stage_name, std::chrono::milliseconds timeout) {
  const std::regex started("started " + stage_name + " \\(pid ([0-9]+),");
  const auto deadline = std::chrono::steady_clock::now() + timeout * hipode::testing::time_scale();
  while (std::chrono::steady_clock::now() < deadline) {
    std::smatch m;
    const std::string err = launcher.stderr_text();
    if (std::regex_search(err, m, started)) return std::stoi(m[1]);
    std::this_thread::sleep_for(20ms);
  }
  return -1;
}

// Every `file` of run folder `straight` is byte-identical to the same file of `killed`, and not empty.
void expect_same_files(const std::string& straight, const std::string& killed, std::initializer_list<const char*> files) {
  for (const char* file : files) {
    std::ifstream a(straight + "/" + file, std::ios::binary), b(killed + "/" + file, std::ios::binary);
    const std::string x((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
    const std::string y((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>());
    EXPECT_FALSE(x.empty()) << killed << "/" << file;
    EXPECT_EQ(x, y) << killed << "/" << file << " differs from the run never killed";
  }
}

}  // namespace

TEST(Launch, ProducerAndTwoRecordersRunToCompletionWithTheirCounts) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  // The launcher on Fast DDS here (the description says cyclone, the other tests keep it).
  Process launcher(kLaunch, launch_args(run, 190, {"--dds", "fastdds"}), logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  ASSERT_EQ(launcher.wait(90s).value_or(-1), 0);
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(summary.at("result"), "ok");
  EXPECT_EQ(summary.at("exit_code"), 0);
  const json& produce = stage(summary, "produce");
  EXPECT_EQ(produce.at("exit_code"), 0);
  EXPECT_EQ(produce.at("result").at("transitions"), 3000);
  EXPECT_EQ(produce.at("result").at("complete_readers"), 2);
  EXPECT_EQ(produce.at("result").at("vendor"), "fastdds");
  for (const std::string r : {"record/a", "record/b"}) {
    const json& rec = stage(summary, r);
    EXPECT_EQ(rec.at("exit_code"), 0) << r;
    EXPECT_EQ(rec.at("result").at("rows"), 3000) << r;
    EXPECT_EQ(rec.at("result").at("ok"), true) << r;
    EXPECT_EQ(rec.at("vendor"), "cyclone");
    // --dds/--domain come first, the stage's args after (with ${stage} substituted).
    const std::vector<std::string> command = rec.at("command");
    ASSERT_GE(command.size(), 7u);
    EXPECT_EQ(command[1], "--dds");
    EXPECT_EQ(command[2], "cyclone");
    EXPECT_EQ(command[4], "190");
    EXPECT_NE(std::find(command.begin(), command.end(), r), command.end()) << "--name ${stage}";
  }
  EXPECT_TRUE(fs::exists(run + "/hopper-random.hdf5")) << "the dataset was made by its make command";
  EXPECT_TRUE(fs::exists(run + "/record-a.hdf5"));
  EXPECT_TRUE(fs::exists(run + "/logs/record/a.out"));
  EXPECT_TRUE(fs::exists(run + "/logs/produce.err"));
  EXPECT_TRUE(fs::exists(run + "/pipeline.yaml"));
  EXPECT_TRUE(fs::exists(run + "/pipeline.resolved.yaml"));
  std::ifstream md_in(run + "/summary.md");
  std::stringstream md;
  md << md_in.rdbuf();
  EXPECT_NE(md.str().find("| produce | producer | fastdds | ok |"), std::string::npos) << md.str();
  // The summary table on stdout: the producer sent 3000, each recorder received 3000.
  const std::string out = launcher.stdout_text();
  EXPECT_NE(out.find("produce-record: ok"), std::string::npos) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("record/a +consumer +cyclone +ok +[0-9.]+ +- +3000"))) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("produce +producer +fastdds +ok +[0-9.]+ +3000"))) << out;
  EXPECT_NE(out.find("plots: none"), std::string::npos) << out;
  // A progress table went to stderr at least once or the run was shorter than a second.
  expect_no_stage_running(summary);
}

TEST(Launch, FailingStageStopsThePipelineAndIsNamed) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  const auto start = std::chrono::steady_clock::now();
  Process launcher(kLaunch, launch_args(run, 191, {"--set", "stages.produce.args=[/nonexistent/file.hdf5, --json]"}),
                   logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  ASSERT_EQ(launcher.wait(40s).value_or(-1), 1);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 30s * hipode::testing::time_scale()) << "the recorders (timeout 60 s) were not stopped";
  const std::string err = launcher.stderr_text();
  EXPECT_NE(err.find("stage 'produce' failed (exit code 1)"), std::string::npos) << err;
  EXPECT_NE(err.find("/nonexistent/file.hdf5"), std::string::npos) << "no tail of the stage's stderr:\n" << err;
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(summary.at("result"), "failed");
  EXPECT_EQ(summary.at("failed_stage"), "produce");
  EXPECT_EQ(stage(summary, "produce").at("exit_code"), 1);
  EXPECT_TRUE(stage(summary, "produce").at("result").is_null()) << "no JSON: shown as '-'";
  EXPECT_NE(stage(summary, "record/a").at("exit_code"), 0);
  expect_no_stage_running(summary);
}

TEST(Launch, StageKilledWhileRunningFailsThePipeline) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  // The producer waits for record/a to finish, so both recorders keep waiting until killed.
  Process launcher(kLaunch, launch_args(run, 192, {"--set", "stages.produce.after=[record/a:done]"}), logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  const int a = started_pid(launcher, "record/a", 30s), b = started_pid(launcher, "record/b", 30s);
  ASSERT_GT(a, 0);
  ASSERT_GT(b, 0);
  std::this_thread::sleep_for(500ms);
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(a, SIGKILL), 0);
  ASSERT_EQ(launcher.wait(30s).value_or(-1), 1);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 15s * hipode::testing::time_scale());
  const std::string err = launcher.stderr_text();
  EXPECT_NE(err.find("stage 'record/a' failed (killed by SIGKILL)"), std::string::npos) << err;
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(summary.at("failed_stage"), "record/a");
  EXPECT_EQ(stage(summary, "produce").at("state"), "not started");
  EXPECT_FALSE(alive(b)) << "record/b left running";
  expect_no_stage_running(summary);
}

TEST(Launch, SigintStopsEveryStageAndExitsNonZero) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch, launch_args(run, 193, {"--set", "stages.produce.after=[record/a:done]"}), logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  const int a = started_pid(launcher, "record/a", 30s), b = started_pid(launcher, "record/b", 30s);
  ASSERT_GT(a, 0);
  ASSERT_GT(b, 0);
  std::this_thread::sleep_for(500ms);
  const auto start = std::chrono::steady_clock::now();
  launcher.kill(SIGINT);
  ASSERT_EQ(launcher.wait(20s).value_or(-1), 4);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 8s * hipode::testing::time_scale()) << "grace is 5 s";
  EXPECT_FALSE(alive(a));
  EXPECT_FALSE(alive(b));
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(summary.at("result"), "interrupted");
  expect_no_stage_running(summary);
}

// A launcher killed outright (SIGKILL: no handler runs) leaves no stage running: each stage was
// started to get SIGTERM when its parent dies (runtime::stop_with_parent_if_asked).
TEST(Launch, SigkillOfTheLauncherLeavesNoStageRunning) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch, launch_args(run, 198, {"--set", "stages.produce.after=[record/a:done]"}), logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  const int a = started_pid(launcher, "record/a", 30s), b = started_pid(launcher, "record/b", 30s);
  ASSERT_GT(a, 0);
  ASSERT_GT(b, 0);
  std::this_thread::sleep_for(500ms);
  launcher.kill(SIGKILL);
  launcher.wait(10s);
  const auto deadline = std::chrono::steady_clock::now() + 15s * hipode::testing::time_scale();
  using hipode::testing::process_running;
  while ((process_running(a) || process_running(b)) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(50ms);
  EXPECT_FALSE(process_running(a)) << "record/a outlived its launcher";
  EXPECT_FALSE(process_running(b)) << "record/b outlived its launcher";
}

// restart: on-failure. The learner, SIGKILLed after its first checkpoint, is started again by the
// launcher, receives the stream again and resumes: its metrics equal those of a run never killed.
TEST(Launch, ALearnerThatFailsIsRestartedAndResumesBitIdentically) {
  const std::string logs = make_log_dir(test_name());
  const std::string pipeline = std::string(HIPODE_SOURCE_DIR) + "/tests/pipeline/pipelines/restart-learner.yaml";
  {
    // 800 steps (the description's 2000 missed the 150 s hang detector under stress-ng --cpu 2 at
    // 14 steps/s); the kill lands after the first checkpoint, at step 100.
    Process straight(kLaunch, {pipeline, "--run-dir", logs + "/straight", "--set", "readers=1", "--set", "steps=800",
                               "--timeout", scaled(180)},
                     logs, "straight");
    ASSERT_EQ(straight.wait(150s).value_or(-1), 0) << straight.stderr_text();
  }
  Process launcher(kLaunch, {pipeline, "--run-dir", logs + "/killed", "--set", "readers=2", "--set", "domain=200",
                             "--set", "steps=800", "--timeout", scaled(180)},
                   logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  const int first = started_pid(launcher, "learn", 30s);
  ASSERT_GT(first, 0);
  const auto deadline = std::chrono::steady_clock::now() + 90s * hipode::testing::time_scale();
  while (!fs::exists(logs + "/killed/learn/checkpoint.ckpt") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(fs::exists(logs + "/killed/learn/checkpoint.ckpt")) << launcher.stderr_text();
  ::kill(first, SIGKILL);
  ASSERT_EQ(launcher.wait(150s).value_or(-1), 0) << launcher.stderr_text();
  EXPECT_NE(launcher.stderr_text().find("restarting it in 0.5 s (restart 1 of 2"), std::string::npos);
  const json summary = read_json(logs + "/killed/summary.json");
  EXPECT_EQ(stage(summary, "learn").at("restarts"), 1);
  EXPECT_TRUE(fs::exists(logs + "/killed/logs/learn.err.1"));
  const json resumed = stage(summary, "learn").at("result");
  EXPECT_GT(resumed.value("resumed_from", 0), 0) << resumed.dump();
  expect_same_files(logs + "/straight/learn", logs + "/killed/learn", {"metrics.jsonl", "evaluations.csv", "policy.ckpt"});
}

// restart: on-failure for the producer, SIGKILLed mid-stream (no end record): started again, it
// publishes its file again as a new incarnation of the same writer, which supersedes the dead one
// (docs/bus.md, "Restarted writers"): both recorders end complete, every row exactly once, the
// batches bit-exact against the new incarnation's end record.
TEST(Launch, AProducerKilledMidStreamIsRestartedAndItsRecordersEndComplete) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch,
                   launch_args(run, 118,
                               {"--set", "stages.produce.restart={when: on-failure, tries: 2, backoff: 0.5}", "--set",
                                "stages.produce.args=[\"${dataset}\", --stream, real, --batch, \"100\", --rate, \"10\", "
                                "--wait-readers, \"3\", --expect-readers, \"2\", --json]",
                                "--timeout", scaled(120)}),
                   logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  const int first = started_pid(launcher, "produce", 60s);
  ASSERT_GT(first, 0);
  // Kill it once the recorders hold part of the stream: the test reads the stream too (it sends no
  // completion the producer waits for: --expect-readers counts two, and it is the third). It is a
  // matched reader all the same, so the producer waits for three: with two, it once began with the
  // test's reader and one recorder, the other recorder matched after the kill and never saw the
  // first incarnation (superseded 0).
  hipode::bus::BusConfig config = hipode::bus::BusConfig::from_environment();
  config.vendor = hipode::bus::Vendor::Cyclone;
  config.domain_id = 118;
  config.network = hipode::bus::Network::Loopback;
  config.participant_name = "launch-test";
  auto participant = hipode::bus::make_participant(config);
  hipode::bus::StreamReaderOptions ro;
  ro.stream = "real";
  ro.reader_name = "launch-test";
  hipode::bus::StreamReader reader(*participant, ro);
  std::vector<hipode::msg::TransitionBatch> got;
  const auto deadline = std::chrono::steady_clock::now() + 60s * hipode::testing::time_scale();
  while (reader.report().transitions_accepted < 800 && std::chrono::steady_clock::now() < deadline)
    reader.poll(got, 20ms);
  ASSERT_GE(reader.report().transitions_accepted, 800u) << launcher.stderr_text();
  ASSERT_LT(reader.report().transitions_accepted, 3000u) << "the stream ended before the kill: no test";
  ASSERT_EQ(::kill(first, SIGKILL), 0);
  ASSERT_EQ(launcher.wait(120s).value_or(-1), 0) << launcher.stderr_text();
  EXPECT_NE(launcher.stderr_text().find("produce failed (killed by SIGKILL); restarting it in 0.5 s"), std::string::npos);
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(stage(summary, "produce").at("restarts"), 1);
  EXPECT_EQ(stage(summary, "produce").at("result").at("transitions"), 3000);
  for (const std::string r : {"record/a", "record/b"}) {
    const json& result = stage(summary, r).at("result");
    EXPECT_EQ(result.at("ok"), true) << r;
    EXPECT_EQ(result.at("rows"), 3000) << r << ": a row missing or recorded twice";
    const json& stream = result.at("streams").at(0);
    EXPECT_EQ(stream.at("complete"), true) << stream.dump();
    EXPECT_EQ(stream.at("superseded"), 1) << stream.dump();
    EXPECT_EQ(stream.at("transitions_accepted"), 3000) << stream.dump();
    for (const json& w : stream.at("writers")) {
      if (w.at("state") == "superseded") continue;
      EXPECT_EQ(w.at("state"), "complete") << w.dump();
      EXPECT_EQ(w.at("digest_ok"), true) << w.dump();
      // What the recorders held of the dead incarnation (the test's reader had 8 batches when it killed
      // it; a recorder may have been a batch or two behind).
      EXPECT_GE(w.at("inherited_batches").get<int>(), 1) << w.dump();
      EXPECT_EQ(w.at("conflicts"), 0) << w.dump();
    }
  }
  expect_no_stage_running(summary);
}

TEST(Launch, TimeoutStopsEveryStage) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch,
                   launch_args(run, 194, {"--set", "stages.produce.after=[record/a:done]", "--timeout", "3", "--grace", "2"}),
                   logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  ASSERT_EQ(launcher.wait(30s).value_or(-1), 3);
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(summary.at("result"), "timeout");
  expect_no_stage_running(summary);
}

TEST(Launch, DryRunPrintsTheResolvedCommandsAndStartsNothing) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch, launch_args(run, 195, {"--dry-run", "--set", "transitions=777", "--set", "stages.record/b.vendor=fastdds"}),
                   logs, "launch");
  ASSERT_EQ(launcher.wait(20s).value_or(-1), 0) << launcher.stderr_text();
  const std::string out = launcher.stdout_text();
  const std::string bin = HIPODE_BIN_DIR;
  EXPECT_NE(out.find(bin + "/hipode-collect --task hopper --steps 777 --seed 3 --no-infos --out " + run + "/hopper-random.hdf5"),
            std::string::npos) << out;
  EXPECT_NE(out.find(bin + "/hipode-record --dds cyclone --domain 195 --network loopback --stream real --name record/a --out " +
                     run + "/record-a.hdf5 --timeout 60 --json"),
            std::string::npos) << out;
  EXPECT_NE(out.find(bin + "/hipode-record --dds fastdds --domain 195"), std::string::npos) << out;
  EXPECT_NE(out.find(bin + "/hipode-produce --dds fastdds --domain 195 --network loopback " + run +
                     "/hopper-random.hdf5 --stream real --wait-readers 2 --expect-readers 2 --json"),
            std::string::npos) << out;
  EXPECT_FALSE(fs::exists(run)) << "--dry-run made the run folder";
}

TEST(Launch, BadDescriptionsAreRefusedNamingTheProblem) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  const auto refused = [&](const std::string& label, std::vector<std::string> more, const std::string& message) {
    Process launcher(kLaunch, launch_args(run, 196, more), logs, label);
    EXPECT_EQ(launcher.wait(20s).value_or(-1), 2) << label;
    EXPECT_NE(launcher.stderr_text().find(message), std::string::npos) << label << ": " << launcher.stderr_text();
  };
  refused("unknown-stage", {"--set", "stages.nope.vendor=cyclone"}, "no stage named 'nope'");
  refused("bad-vendor", {"--set", "stages.produce.vendor=opendds"}, "vendor must be fastdds or cyclone");
  refused("unknown-var", {"--set", "stages.produce.args=[${nothing}]"}, "unknown substitution ${nothing}");
  refused("cycle", {"--set", "stages.record/a.after=[produce]"}, "form a cycle");
  refused("no-exe", {"--set", "stages.produce.exe=hipode-does-not-exist"}, "no executable");
  EXPECT_FALSE(fs::exists(run + "/logs/produce.out"));
}

TEST(Launch, ProgressTableShowsTheStagesStatusAndLearnerReportsFromTheBus) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch, launch_args(run, 197, {"--set", "stages.produce.after=[record/a:done]"}), logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  ASSERT_GT(started_pid(launcher, "record/b", 30s), 0);
  // This test plays a stage that publishes status (by component name) and a learner's report: the
  // producer, which waits for record/a and so does not run to publish its own.
  hipode::bus::BusConfig config = hipode::bus::BusConfig::from_environment();
  config.vendor = hipode::bus::Vendor::FastDDS;
  config.domain_id = 197;
  config.network = hipode::bus::Network::Loopback;
  config.participant_name = "launch-test";
  auto participant = hipode::bus::make_participant(config);
  hipode::bus::StatusPublisher status(*participant, "produce", "producer");
  hipode::bus::StatusPublisher outsider(*participant, "somebody/else", "tool");
  auto reports = participant->writer<hipode::msg::LearnerReport>(hipode::bus::kLearnerReportTopic, "status");
  hipode::msg::LearnerReport report;
  report.learner = "record/a";
  report.algorithm = "td3bc";
  report.step = 1000;
  report.normalized_score = 55.5f;
  report.best_normalized_score = 60.0f;
  // The recorders publish their own status; under load it may reach the launcher a table after
  // the test's own rows (stress round of 2026-12-24), so the wait is for both.
  const std::regex recorder_row("record/b +cyclone +[0-9]+ +running, ready +[0-9]+ +running +0 +0 .*recording real: 0 transitions");
  const auto deadline = std::chrono::steady_clock::now() + 20s * hipode::testing::time_scale();
  bool shown = false, recorder_shown = false;
  while (!(shown && recorder_shown) && std::chrono::steady_clock::now() < deadline) {
    status.running("publishing 42 rows", 42, 7);
    outsider.running("just looking", 1, 2);
    reports.write(report);
    std::this_thread::sleep_for(300ms);
    const std::string err = launcher.stderr_text();
    shown = err.find("publishing 42 rows") != std::string::npos && err.find("55.5 / 60") != std::string::npos &&
            err.find("somebody/else (not launched)") != std::string::npos;
    recorder_shown = std::regex_search(err, recorder_row);
  }
  EXPECT_TRUE(shown) << launcher.stderr_text();
  EXPECT_TRUE(std::regex_search(launcher.stderr_text(), std::regex("produce +fastdds +- +waiting \\(for record/a done\\) +- +running +42 +7")))
      << launcher.stderr_text();
  EXPECT_TRUE(recorder_shown) << launcher.stderr_text();
  launcher.kill(SIGINT);
  ASSERT_EQ(launcher.wait(20s).value_or(-1), 4);
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(stage(summary, "produce").at("last_status").at("detail"), "publishing 42 rows");
  EXPECT_EQ(stage(summary, "record/a").at("last_report").at("normalized_score"), 55.5);
  expect_no_stage_running(summary);
}

// --progress tty into a pipe (a terminal of unknown size): the table is redrawn in place, each
// redraw going up over exactly the table before it, the launcher's messages above the tables,
// and the last table, left in place, shows every stage ended with a full bar. Without the option,
// into a pipe, the tables are appended as before (the other tests read them).
TEST(Launch, ProgressTtyRedrawsOneTableInPlaceWithBarsAndMessagesAboveIt) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch, {kPipeline, "--run-dir", run, "--set", "domain=122", "--progress-every", "0.2", "--progress", "tty"},
                   logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  ASSERT_EQ(launcher.wait(90s).value_or(-1), 0);
  const std::string err = launcher.stderr_text();
  const hipode::testing::InPlaceOutput drawn = hipode::testing::split_in_place(err);
  ASSERT_GE(drawn.cleared.size(), 2u) << err;
  for (size_t i = 0; i < drawn.cleared.size(); ++i) {
    const std::vector<std::string>& table = drawn.cleared[i];
    ASSERT_EQ(table.size(), drawn.counts[i]) << err;
    EXPECT_EQ(table.front().rfind("== produce-record at ", 0), 0u) << "went up over more or less than the table: " << err;
    for (const std::string& line : table) EXPECT_EQ(line.find("hipode-launch:"), std::string::npos) << err;
  }
  const std::string& last = drawn.after_last_clear;
  const size_t final_table = last.find("== produce-record at ");
  ASSERT_NE(final_table, std::string::npos) << err;
  const std::string table = last.substr(final_table);
  EXPECT_EQ(table.find("== produce-record at "), table.rfind("== produce-record at ")) << "one final table: " << table;
  EXPECT_NE(table.find(" s, ok ==\n"), std::string::npos) << table;
  EXPECT_NE(table.find("progress"), std::string::npos) << table;
  for (const char* row : {"produce +fastdds", "record/a +cyclone", "record/b +cyclone"})
    EXPECT_TRUE(std::regex_search(table, std::regex(std::string(row) + " +[0-9]+ +exited 0 +[0-9]+ +\\[#{10}\\] 100%")))
        << row << " in\n" << table;
  EXPECT_LT(err.find("hipode-launch: started produce"), err.rfind("== produce-record at ")) << err;
  EXPECT_EQ(launcher.stdout_text().find('\x1b'), std::string::npos) << "the summary on stdout has no escapes";
}

TEST(Launch, SummaryShowsAugmenterAndLearnerResultsAndDashesForTheUnknown) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch,
                   {std::string(HIPODE_SOURCE_DIR) + "/tests/pipeline/pipelines/summary-keys.yaml", "--run-dir", run, "--no-bus"},
                   logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  ASSERT_EQ(launcher.wait(30s).value_or(-1), 0);
  const std::string out = launcher.stdout_text();
  EXPECT_TRUE(std::regex_search(out, std::regex("augment/shard0 +augmenter +fastdds +ok +[0-9.]+ +1234 +40000 +1234 / 3766 \\(0.2468\\) +- +candidates 5000, value lift 0.75")))
      << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("learn/td3bc-synthetic +consumer +fastdds +ok +[0-9.]+ +- +80000 \\+ 2468 synthetic +- +51.25 / 57.5 +td3bc, 10000 steps, return 1650.5 \\+- 80.25")))
      << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("odd +consumer +fastdds +ok +[0-9.]+ +- +many +- +- +-"))) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("silent +tool +fastdds +ok +[0-9.]+ +- +- +- +- +no JSON result"))) << out;
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(stage(summary, "learn/td3bc-synthetic").at("result").at("best_score"), 57.5);
  EXPECT_TRUE(stage(summary, "silent").at("result").is_null());
  EXPECT_EQ(stage(summary, "with-env").at("result").at("rows"), 77) << "env of the stage";
  EXPECT_EQ(stage(summary, "with-env").at("result").at("stage"), "with-env");
}

// hipode-make-datasets (deploy/make-datasets.sh) on the hopper recipe at a tiny scale: makes the
// file from its segments, keeps it when it matches, makes it again when it does not.
TEST(MakeDatasets, MakesTheRecipeKeepsAValidFileAndRemakesABadOne) {
  const std::string logs = make_log_dir(test_name()), out_dir = logs + "/data";
  const std::string tool = std::string(HIPODE_BIN_DIR) + "/hipode-make-datasets";
  const auto run = [&](const std::string& label, std::vector<std::string> more = {}) {
    std::vector<std::string> args{"--task", "hopper", "--kind", "medium-replay", "--scale", "0.005", "--out-dir", out_dir, "--json"};
    args.insert(args.end(), more.begin(), more.end());
    Process p(tool, args, logs, label);
    EXPECT_EQ(p.wait(60s).value_or(-1), 0) << p.stderr_text();
    try {
      return json::parse(p.last_stdout_line()).at("datasets").at(0);
    } catch (const std::exception& e) {
      ADD_FAILURE() << label << ": " << e.what() << "\n" << p.stdout_text();
      return json::object();
    }
  };
  const std::string file = out_dir + "/hopper-medium-replay-x0.005.hdf5";
  const json made = run("first");
  EXPECT_EQ(made.value("file", ""), file);
  EXPECT_EQ(made.value("made", false), true);
  EXPECT_EQ(made.value("transitions", 0), 2000);  // 200 + 600 + 600 + 600
  ASSERT_EQ(made.at("segments").size(), 4u);
  EXPECT_EQ(made.at("segments").at(0).at("name"), "random");
  EXPECT_EQ(made.at("segments").at(3).at("steps"), 600);
  EXPECT_LT(made.at("segments").at(0).at("mean_return").get<double>(),
            made.at("segments").at(3).at("mean_return").get<double>()) << "random does better than medium";
  EXPECT_GT(made.value("episodes", 0), 10);
  const json kept = run("second");
  EXPECT_EQ(kept.value("made", true), false) << "a valid file was made again";
  EXPECT_EQ(kept.value("mean_return", 0.0), made.value("mean_return", 1.0));
  fs::resize_file(file, fs::file_size(file) / 2);
  const json remade = run("truncated");
  EXPECT_EQ(remade.value("made", false), true) << "a truncated file was kept";
  EXPECT_EQ(remade.value("mean_return", 0.0), made.value("mean_return", 1.0)) << "same recipe, same data";
  // A file of another build (another instruction set or compiler: other floats) is made again.
  {
    hipode::data::Dataset other = hipode::data::read_d4rl(file);
    EXPECT_EQ(other.metadata.count("build"), 1u) << "a dataset names the build that made it";
    other.metadata["build"] = std::string("x86-64-v4, gcc 99.0.0");
    hipode::data::write_d4rl(file, other);
  }
  Process other_build(tool, {"--task", "hopper", "--kind", "medium-replay", "--scale", "0.005", "--out-dir", out_dir},
                      logs, "other-build");
  EXPECT_EQ(other_build.wait(60s).value_or(-1), 0) << other_build.stderr_text();
  EXPECT_NE(other_build.stderr_text().find("made by another build (x86-64-v4, gcc 99.0.0; this one is "),
            std::string::npos)
      << other_build.stderr_text();
  Process unknown(tool, {"--kind", "superb", "--out-dir", out_dir}, logs, "unknown-kind");
  EXPECT_EQ(unknown.wait(30s).value_or(-1), 2);
  EXPECT_NE(unknown.stderr_text().find("no kind 'superb'"), std::string::npos) << unknown.stderr_text();
}

// Without --task every recipe of the folder is made (one command for every task's datasets);
// --default makes only the recipes that name one; a task without a recipe is refused by name.
TEST(MakeDatasets, EveryRecipeOfTheFolderUnlessTasksAreNamed) {
  const std::string logs = make_log_dir(test_name()), out_dir = logs + "/data", recipes = logs + "/recipes";
  fs::create_directories(recipes);
  std::ofstream(recipes + "/hopper.yaml") << "task: hopper\nseed: 4\nkinds:\n  random:\n    segments:\n"
                                             "      - {name: random, policy: random, steps: 300}\n"
                                             "default: {kind: random, scale: 0.5}\n";
  std::ofstream(recipes + "/walker2d.yaml") << "task: walker2d\nseed: 4\nkinds:\n  random:\n    segments:\n"
                                               "      - {name: random, policy: random, steps: 200}\n";
  const std::string tool = std::string(HIPODE_BIN_DIR) + "/hipode-make-datasets";
  const auto run = [&](const std::string& label, std::vector<std::string> more) {
    std::vector<std::string> args{"--recipes", recipes, "--out-dir", out_dir, "--json"};
    args.insert(args.end(), more.begin(), more.end());
    Process p(tool, args, logs, label);
    EXPECT_EQ(p.wait(60s).value_or(-1), 0) << p.stderr_text();
    try {
      return json::parse(p.last_stdout_line()).at("datasets");
    } catch (const std::exception& e) {
      ADD_FAILURE() << label << ": " << e.what() << "\n" << p.stdout_text();
      return json::array();
    }
  };
  const json all = run("all", {});
  ASSERT_EQ(all.size(), 2u) << all.dump();
  EXPECT_EQ(all.at(0).at("file"), out_dir + "/hopper-random.hdf5");
  EXPECT_EQ(all.at(0).at("transitions"), 300);
  EXPECT_EQ(all.at(1).at("file"), out_dir + "/walker2d-random.hdf5");
  EXPECT_EQ(all.at(1).at("transitions"), 200);
  // A random walker falls within about 20 steps: its normalized return is near D4RL's 0.
  EXPECT_NEAR(all.at(1).at("normalized_mean_return").get<double>(), 0.0, 2.0);
  const json defaults = run("default", {"--default"});
  ASSERT_EQ(defaults.size(), 1u) << defaults.dump();
  EXPECT_EQ(defaults.at(0).at("file"), out_dir + "/hopper-random-x0.5.hdf5");
  EXPECT_EQ(defaults.at(0).at("transitions"), 150);
  Process missing(tool, {"--recipes", recipes, "--task", "ant", "--out-dir", out_dir}, logs, "missing-task");
  EXPECT_EQ(missing.wait(30s).value_or(-1), 2);
  EXPECT_NE(missing.stderr_text().find("no recipe for task 'ant'"), std::string::npos) << missing.stderr_text();
  EXPECT_NE(missing.stderr_text().find("(recipes: hopper walker2d)"), std::string::npos) << missing.stderr_text();
  Process no_default(tool, {"--recipes", recipes, "--task", "walker2d", "--default", "--out-dir", out_dir}, logs,
                     "no-default");
  EXPECT_EQ(no_default.wait(30s).value_or(-1), 2);
  EXPECT_NE(no_default.stderr_text().find("has no 'default'"), std::string::npos) << no_default.stderr_text();
  // A recipe naming a missing actor file is refused before anything is made.
  const std::string broken = logs + "/broken-recipes";
  fs::create_directories(broken);
  std::ofstream(broken + "/hopper.yaml") << "task: hopper\nkinds:\n  random:\n    segments:\n"
                                            "      - {name: random, policy: random, steps: 100}\n  medium:\n"
                                            "    segments:\n      - {name: m, policy: \"actor:no/such.ckpt\", steps: 100}\n";
  Process missing_actor(tool, {"--recipes", broken, "--out-dir", logs + "/broken-data"}, logs, "missing-actor");
  EXPECT_EQ(missing_actor.wait(30s).value_or(-1), 2);
  EXPECT_NE(missing_actor.stderr_text().find("hopper medium: actor file no/such.ckpt not found"), std::string::npos)
      << missing_actor.stderr_text();
  EXPECT_FALSE(fs::exists(logs + "/broken-data/hopper-random.hdf5")) << "made a dataset before checking the recipe";
  // A default naming a kind the recipe does not have is refused when the recipe is read.
  const std::string wrong_default = logs + "/wrong-default";
  fs::create_directories(wrong_default);
  std::ofstream(wrong_default + "/hopper.yaml") << "task: hopper\nkinds:\n  random:\n    segments:\n"
                                                   "      - {name: random, policy: random, steps: 100}\n"
                                                   "default: {kind: medium, scale: 0.5}\n";
  Process bad_default(tool, {"--recipes", wrong_default, "--out-dir", logs + "/wrong-data"}, logs, "wrong-default");
  EXPECT_EQ(bad_default.wait(30s).value_or(-1), 2);
  EXPECT_NE(bad_default.stderr_text().find("default kind 'medium' is not one of its kinds (kinds: random)"),
            std::string::npos)
      << bad_default.stderr_text();
  EXPECT_FALSE(fs::exists(logs + "/wrong-data/hopper-random.hdf5"));
}

// The committed recipes (deploy/datasets/*.yaml) at 1/250 of D4RL's sizes (4 000 rows for 1M: a few
// whole 1 000-step expert episodes, not one cut short): every kind of every
// task is made from the committed actors (a missing or foreign actor file fails hipode-collect), and
// the kinds rank as D4RL's do: random < medium-replay < medium < expert.
TEST(MakeDatasets, CommittedRecipesMakeEveryKindInD4rlOrder) {
  const std::string logs = make_log_dir(test_name()), out_dir = logs + "/data";
  Process p(std::string(HIPODE_BIN_DIR) + "/hipode-make-datasets", {"--scale", "0.004", "--out-dir", out_dir, "--json"},
            logs, "make");
  ASSERT_EQ(p.wait(120s).value_or(-1), 0) << p.stderr_text();
  const json made = json::parse(p.last_stdout_line());
  std::map<std::string, std::map<std::string, double>> score;
  for (const json& d : made.at("datasets"))
    score[d.at("task").get<std::string>()][d.at("kind").get<std::string>()] =
        d.at("normalized_mean_return").get<double>();
  for (const char* task : {"hopper", "halfcheetah", "walker2d"}) {
    ASSERT_EQ(score.count(task), 1u) << "no recipe for " << task;
    auto& s = score[task];
    for (const char* kind : {"random", "medium", "medium-replay", "expert", "medium-expert"})
      EXPECT_EQ(s.count(kind), 1u) << task << " has no kind " << kind;
    EXPECT_NEAR(s["random"], 0.0, 5.0) << task;
    EXPECT_LT(s["random"], s["medium-replay"]) << task;
    EXPECT_LT(s["medium-replay"], s["medium"]) << task;
    EXPECT_LT(s["medium"], s["expert"]) << task;
    EXPECT_GT(s["expert"], 75.0) << task << ": the expert scores below 75 normalized";
  }
}

// ---------------------------------------------------------------------------------------------
// The whole pipeline (tests/pipeline/pipelines/tiny.yaml): producer, two augmenter shards on
// both vendors, three learners. Domains 210..213, 119..120.

namespace {

const std::string kTiny = std::string(HIPODE_SOURCE_DIR) + "/tests/pipeline/pipelines/tiny.yaml";

std::vector<std::string> tiny_args(const std::string& run_dir, int domain, std::vector<std::string> more = {}) {
  std::vector<std::string> args{kTiny, "--run-dir", run_dir, "--set", "domain=" + std::to_string(domain), "--timeout",
                                scaled(150)};
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

uint64_t result_count(const json& s, const char* key) {
  const json& r = s.at("result");
  return r.is_object() && r.contains(key) ? r.at(key).get<uint64_t>() : ~0ull;
}

}  // namespace

TEST(WholePipeline, EveryLearnersAccountingReconcilesWithProducerAndAugmenters) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch, tiny_args(run, 210), logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  ASSERT_EQ(launcher.wait(150s).value_or(-1), 0);
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(summary.at("result"), "ok");
  const json &produce = stage(summary, "produce"), &a0 = stage(summary, "augment/shard0"),
             &a1 = stage(summary, "augment/shard1");
  const uint64_t real = result_count(produce, "transitions");
  EXPECT_EQ(real, 3000u);
  EXPECT_EQ(produce.at("result").at("complete_readers"), 5);
  // Each shard saw the whole real stream and kept its episodes; together they cover it.
  EXPECT_EQ(result_count(a0, "real_received"), real);
  EXPECT_EQ(result_count(a1, "real_received"), real);
  EXPECT_EQ(result_count(a0, "shard_transitions") + result_count(a1, "shard_transitions"), real);
  const uint64_t synthetic = result_count(a0, "synthetic_published") + result_count(a1, "synthetic_published");
  EXPECT_EQ(synthetic, result_count(a0, "accepted") + result_count(a1, "accepted"));
  EXPECT_GT(synthetic, 0u);
  EXPECT_EQ(a0.at("result").at("vendor"), "fastdds");
  EXPECT_EQ(a1.at("result").at("vendor"), "cyclone");
  // Every learner got every real transition; the two that mix synthetic data got all of it,
  // the late one too, though both streams were published before it started.
  for (const char* name : {"learn/td3bc-real", "learn/td3bc-hipode", "learn/late"}) {
    const json& l = stage(summary, name);
    EXPECT_EQ(result_count(l, "real_received"), real) << name;
    EXPECT_EQ(l.at("result").at("complete"), true) << name;
    EXPECT_TRUE(l.at("result").at("last_score").is_number()) << name;
  }
  EXPECT_EQ(result_count(stage(summary, "learn/td3bc-real"), "synthetic_received"), 0u);
  EXPECT_EQ(result_count(stage(summary, "learn/td3bc-hipode"), "synthetic_received"), synthetic);
  EXPECT_EQ(result_count(stage(summary, "learn/late"), "synthetic_received"), synthetic);
  // The late learner started after the first had finished.
  const std::string err = launcher.stderr_text();
  EXPECT_LT(err.find("learn/td3bc-real finished"), err.find("started learn/late")) << err;
  // The summary table names every stage; the plots are listed.
  for (const char* name : {"produce", "augment/shard0", "augment/shard1", "learn/td3bc-real", "learn/td3bc-hipode", "learn/late"})
    EXPECT_NE(err.find(name), std::string::npos) << name;
  EXPECT_TRUE(fs::exists(run + "/augment/shard0/values.png"));
  EXPECT_TRUE(fs::exists(run + "/learn/td3bc-hipode/learning_curve.png"));
  // And one chart of every learner, named by the summary.
  EXPECT_TRUE(fs::exists(run + "/learning_curves.png"));
  EXPECT_EQ(summary.at("learning_curves").at("learners"), (json{"learn/td3bc-real", "learn/td3bc-hipode", "learn/late"}));
  EXPECT_NE(launcher.stdout_text().find("learning curves: " + run + "/learning_curves.png (3 learners)"), std::string::npos)
      << launcher.stdout_text();
  std::ifstream md_in(run + "/summary.md");
  std::stringstream md;
  md << md_in.rdbuf();
  EXPECT_NE(md.str().find("[learning_curves.png](learning_curves.png)"), std::string::npos) << md.str();
  expect_no_stage_running(summary);
}

// An augmenter shard with restart: on-failure, SIGKILLed mid-training: the launcher starts it
// again, it takes the real stream again, resumes from its checkpoint and publishes what an
// uninterrupted shard publishes (it had put nothing on the synthetic stream before it died), so
// the mixing learner ends with byte-identical metrics.
TEST(WholePipeline, AnAugmenterShardKilledMidTrainingIsRestartedAndTheLearnersEndTheSame) {
  const std::string logs = make_log_dir(test_name());
  // 800 steps, killed after the checkpoint at 200 (1600 missed the 150 s hang detector under stress-ng).
  const std::vector<std::string> common{"--set", "augment_steps=800", "--set", "augment_checkpoint=200", "--set",
                                        "stages.augment/shard0.restart={when: on-failure, tries: 1, backoff: 0.2}"};
  {
    Process straight(kLaunch, tiny_args(logs + "/straight", 212, common), logs, "straight");
    ASSERT_EQ(straight.wait(150s).value_or(-1), 0) << straight.stderr_text();
  }
  std::vector<std::string> killed_args = common;
  killed_args.insert(killed_args.end(), {"--set", "real_readers=6"});  // the restarted shard reads 'real' again
  Process launcher(kLaunch, tiny_args(logs + "/killed", 213, killed_args), logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  const int shard0 = started_pid(launcher, "augment/shard0", 30s);
  ASSERT_GT(shard0, 0);
  const std::string checkpoint = logs + "/killed/augment/shard0/augmenter.ckpt";
  const auto deadline = std::chrono::steady_clock::now() + 90s * hipode::testing::time_scale();
  while (!fs::exists(checkpoint) && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(fs::exists(checkpoint)) << launcher.stderr_text();
  ::kill(shard0, SIGKILL);
  ASSERT_EQ(launcher.wait(150s).value_or(-1), 0) << launcher.stderr_text();
  const json summary = read_json(logs + "/killed/summary.json");
  EXPECT_EQ(stage(summary, "augment/shard0").at("restarts"), 1);
  EXPECT_GT(stage(summary, "augment/shard0").at("result").value("resumed_from", 0), 0);
  expect_same_files(logs + "/straight/learn/td3bc-hipode", logs + "/killed/learn/td3bc-hipode",
                    {"metrics.jsonl", "evaluations.csv"});
}

// The same shard SIGKILLed while it publishes (batches of 32 at 20 a second, so the kill lands
// mid-stream): its restart resumes from the checkpoint, makes the same synthetic stream and
// publishes it as a new incarnation, which supersedes the dead one: the mixing learners count every
// synthetic transition once and end byte-identical to a run never killed.
TEST(WholePipeline, AnAugmenterShardKilledWhilePublishingIsSupersededByItsRestart) {
  const std::string logs = make_log_dir(test_name());
  const std::vector<std::string> common{"--set", "augment_batch=32", "--set", "publish_rate=20", "--set",
                                        "stages.augment/shard0.restart={when: on-failure, tries: 1, backoff: 0.2}"};
  {
    Process straight(kLaunch, tiny_args(logs + "/straight", 119, common), logs, "straight");
    ASSERT_EQ(straight.wait(150s).value_or(-1), 0) << straight.stderr_text();
  }
  std::vector<std::string> killed_args = common;
  killed_args.insert(killed_args.end(), {"--set", "real_readers=6"});  // the restarted shard reads 'real' again
  Process launcher(kLaunch, tiny_args(logs + "/killed", 120, killed_args), logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  const int shard0 = started_pid(launcher, "augment/shard0", 30s);
  ASSERT_GT(shard0, 0);
  // The shard's own status says how far it has published.
  hipode::bus::BusConfig config = hipode::bus::BusConfig::from_environment();
  config.vendor = hipode::bus::Vendor::Cyclone;
  config.domain_id = 120;
  config.network = hipode::bus::Network::Loopback;
  config.participant_name = "launch-test";
  auto participant = hipode::bus::make_participant(config);
  auto status = participant->reader<hipode::msg::ComponentStatus>(hipode::bus::kStatusTopic, "status");
  uint64_t published = 0;
  const auto deadline = std::chrono::steady_clock::now() + 120s * hipode::testing::time_scale();
  std::vector<hipode::msg::ComponentStatus> got;
  while (published < 128 && std::chrono::steady_clock::now() < deadline) {
    status.wait(50ms);
    got.clear();
    status.take(got);
    for (const auto& s : got)
      if (s.component_name == "augment/shard0" && s.detail.rfind("publishing", 0) == 0) published = s.items_out;
  }
  ASSERT_GE(published, 128u) << launcher.stderr_text();
  ASSERT_EQ(::kill(shard0, SIGKILL), 0);
  ASSERT_EQ(launcher.wait(150s).value_or(-1), 0) << launcher.stderr_text();
  const json summary = read_json(logs + "/killed/summary.json");
  EXPECT_EQ(stage(summary, "augment/shard0").at("restarts"), 1);
  const json& restarted = stage(summary, "augment/shard0").at("result");
  const json& straight = read_json(logs + "/straight/summary.json");
  EXPECT_EQ(restarted.at("synthetic_published"),
            stage(straight, "augment/shard0").at("result").at("synthetic_published"));
  for (const char* learner : {"learn/td3bc-hipode", "learn/late"}) {
    const json& l = stage(summary, learner).at("result");
    EXPECT_EQ(l.at("complete"), true) << learner;
    for (const json& stream : l.at("streams")) {
      if (stream.at("stream") != "synthetic") continue;
      EXPECT_EQ(stream.at("complete"), true) << stream.dump();
      // The late learner may join after the dead incarnation's last sign of life, and never see it.
      if (std::string(learner) == "learn/td3bc-hipode") {
        EXPECT_EQ(stream.at("superseded"), 1) << stream.dump();
      }
    }
  }
  expect_same_files(logs + "/straight/learn/td3bc-hipode", logs + "/killed/learn/td3bc-hipode",
                    {"metrics.jsonl", "evaluations.csv"});
}

TEST(WholePipeline, KillingAnAugmenterShardFailsThePipelineNamingIt) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  // Long training, so the shard is killed mid-way.
  Process launcher(kLaunch, tiny_args(run, 211, {"--set", "augment_steps=1000000"}), logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  const int shard1 = started_pid(launcher, "augment/shard1", 30s);
  ASSERT_GT(shard1, 0);
  std::this_thread::sleep_for(3s);
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(shard1, SIGKILL), 0);
  ASSERT_EQ(launcher.wait(40s).value_or(-1), 1);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 25s * hipode::testing::time_scale()) << "grace is 5 s";
  const std::string err = launcher.stderr_text();
  EXPECT_NE(err.find("stage 'augment/shard1' failed (killed by SIGKILL)"), std::string::npos) << err;
  const json summary = read_json(run + "/summary.json");
  EXPECT_EQ(summary.at("failed_stage"), "augment/shard1");
  expect_no_stage_running(summary);
}

// ---------------------------------------------------------------------------------------------
// Hosts on one machine: produce-record.yaml with hosts h1 (produce) and h2 (the recorders), both at
// 127.0.0.1, one launcher per host (--host), network peers. Domains 214, 215, 121, one per test that
// joins the bus: ctest runs them side by side, and a launcher on a shared domain hears the other
// test's hosts (the namespaced tests/hosts/ tests use 214..219 in their own network namespaces).

namespace {

std::vector<std::string> hosts_args(const std::string& run_dir, int domain, std::vector<std::string> more = {}) {
  std::vector<std::string> args = launch_args(run_dir, domain,
                                              {"--set", "hosts={h1: 127.0.0.1, h2: 127.0.0.1}", "--set",
                                               "network=peers", "--set", "stages.produce.host=h1", "--set",
                                               "stages.record/a.host=h2", "--set", "stages.record/b.host=h2",
                                               "--set", "host_timeout=20"});
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

}  // namespace

TEST(LaunchHosts, DescriptionsWithHostsAreCheckedAndDryRunPrintsOneHostsCommands) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  const auto refused = [&](const std::string& label, std::vector<std::string> more, const std::string& message) {
    Process launcher(kLaunch, hosts_args(run, 214, more), logs, label);
    EXPECT_EQ(launcher.wait(20s).value_or(-1), 2) << label;
    EXPECT_NE(launcher.stderr_text().find(message), std::string::npos) << label << ": " << launcher.stderr_text();
  };
  refused("no-host", {}, "places its stages on hosts (h1, h2): run `hipode-launch");
  refused("unknown-host", {"--host", "h9"}, "--host h9 is none of the hosts");
  refused("stage-without-host", {"--host", "h1", "--set", "stages.produce.host="}, "'host' is required when the description has hosts");
  refused("stage-on-no-host", {"--host", "h1", "--set", "stages.produce.host=h7"}, "host 'h7' is none of the hosts (h1, h2)");
  refused("cyclone-discovery-server", {"--host", "h1", "--set", "network={discovery_server: h1}"},
          "vendor cyclone cannot join a Fast DDS discovery server");
  refused("discovery-server-not-a-host", {"--host", "h1", "--set", "network={discovery_server: h5}"},
          "network.discovery_server must name a host");
  refused("bad-network", {"--host", "h1", "--set", "network=peers=,"}, "has an empty entry");
  {
    Process launcher(kLaunch, launch_args(run, 214, {"--host", "h1"}), logs, "host-without-hosts");
    EXPECT_EQ(launcher.wait(20s).value_or(-1), 2);
    EXPECT_NE(launcher.stderr_text().find("has no hosts"), std::string::npos) << launcher.stderr_text();
  }
  Process dry(kLaunch, hosts_args(run, 214, {"--host", "h2", "--dry-run"}), logs, "dry-run");
  ASSERT_EQ(dry.wait(20s).value_or(-1), 0) << dry.stderr_text();
  const std::string out = dry.stdout_text();
  EXPECT_NE(out.find("hipode-record --dds cyclone --domain 214 --network peers=127.0.0.1,127.0.0.1 --stream real --name record/a"),
            std::string::npos) << out;
  EXPECT_EQ(out.find("hipode-produce"), std::string::npos) << "h2's dry run prints h1's producer:\n" << out;
  EXPECT_EQ(out.find("hipode-collect"), std::string::npos) << "the dataset is h1's (its producer names it):\n" << out;

  // The discovery server's host prints the server's command, on hipode's UDP profile (Fast DDS's
  // builtin transports leave shared memory behind: Hosts.NetworkProfiles checks that it does not).
  Process server_host(kLaunch,
                      hosts_args(run, 214, {"--host", "h1", "--dry-run", "--set", "network={discovery_server: h1, port: 11900}",
                                            "--set", "stages.record/a.vendor=fastdds", "--set",
                                            "stages.record/b.vendor=fastdds", "--set", "status_vendor=fastdds"}),
                      logs, "dry-run-discovery-server");
  ASSERT_EQ(server_host.wait(20s).value_or(-1), 0) << server_host.stderr_text();
  const char* qos_dir = std::getenv("HIPODE_QOS_DIR");
  const std::string qos = qos_dir && *qos_dir ? qos_dir : std::string(HIPODE_SOURCE_DIR) + "/deploy/qos";
  EXPECT_NE(server_host.stdout_text().find("\nfastdds discovery -i 0 -l 127.0.0.1 -p 11900 -x hipode_discovery_server@" +
                                           qos + "/fastdds.xml\n"),
            std::string::npos)
      << server_host.stdout_text();
}

TEST(LaunchHosts, ALauncherPerHostRunsItsStagesAndBothEndWithTheWholePipeline) {
  const std::string logs = make_log_dir(test_name());
  Process h2(kLaunch, hosts_args(logs + "/h2", 214, {"--host", "h2"}), logs, "h2");
  Process h1(kLaunch, hosts_args(logs + "/h1", 214, {"--host", "h1", "--dds", "fastdds"}), logs, "h1");
  hipode::testing::DumpOnFailure dump{&h1, &h2};
  ASSERT_EQ(h1.wait(120s).value_or(-1), 0);
  ASSERT_EQ(h2.wait(30s).value_or(-1), 0);
  const json s1 = read_json(logs + "/h1/summary.json"), s2 = read_json(logs + "/h2/summary.json");
  EXPECT_EQ(s1.at("host"), "h1");
  EXPECT_EQ(s2.at("network"), "peers=127.0.0.1,127.0.0.1");
  // Each ran its own stages and saw the other's end with exit code 0.
  EXPECT_EQ(stage(s1, "produce").at("remote"), false);
  EXPECT_EQ(stage(s1, "produce").at("result").at("transitions"), 3000);
  EXPECT_EQ(stage(s1, "produce").at("result").at("complete_readers"), 2);
  EXPECT_EQ(stage(s2, "produce").at("remote"), true);
  for (const char* r : {"record/a", "record/b"}) {
    EXPECT_EQ(stage(s1, r).at("remote"), true) << r;
    EXPECT_EQ(stage(s1, r).at("exit_code"), 0) << r;
    EXPECT_EQ(stage(s2, r).at("result").at("rows"), 3000) << r;
  }
  EXPECT_EQ(stage(s2, "produce").at("exit_code"), 0);
  // h1 follows h2's stages: they are in its summary, as h2's. (Its progress table may never show
  // them: since the recorders publish their own status, h1 can see them ready and finish within
  // one progress period.)
  EXPECT_NE(h1.stdout_text().find("record/a @h2"), std::string::npos) << "h1's summary lacks h2's stages";
  EXPECT_FALSE(fs::exists(logs + "/h2/hopper-random.hdf5")) << "h2 made the dataset it does not use";
}

TEST(LaunchHosts, AStageThatFailsOnOneHostFailsTheLauncherOfEveryHost) {
  const std::string logs = make_log_dir(test_name());
  const std::vector<std::string> bad{"--set", "stages.produce.args=[/nonexistent/file.hdf5, --json]"};
  std::vector<std::string> a1 = hosts_args(logs + "/h1", 215, bad), a2 = hosts_args(logs + "/h2", 215, bad);
  a1.insert(a1.end(), {"--host", "h1"});
  a2.insert(a2.end(), {"--host", "h2"});
  Process h2(kLaunch, a2, logs, "h2");
  Process h1(kLaunch, a1, logs, "h1");
  hipode::testing::DumpOnFailure dump{&h1, &h2};
  EXPECT_EQ(h1.wait(90s).value_or(-1), 1);
  EXPECT_EQ(h2.wait(60s).value_or(-1), 1);
  EXPECT_NE(h1.stderr_text().find("stage 'produce' failed"), std::string::npos) << h1.stderr_text();
  EXPECT_NE(h2.stderr_text().find("stage 'produce' on host h1 failed (exit code"), std::string::npos) << h2.stderr_text();
  const json s2 = read_json(logs + "/h2/summary.json");
  EXPECT_EQ(s2.at("failed_stage"), "produce");
  expect_no_stage_running(s2);
}

TEST(LaunchHosts, AHostWhoseLauncherNeverComesFailsThePipelineAfterHostTimeout) {
  const std::string logs = make_log_dir(test_name());
  Process h2(kLaunch, hosts_args(logs + "/h2", 121, {"--host", "h2", "--set", "host_timeout=3"}), logs, "h2");
  hipode::testing::DumpOnFailure dump{&h2};
  EXPECT_EQ(h2.wait(40s).value_or(-1), 1);
  EXPECT_NE(h2.stderr_text().find("host h1's launcher did not appear on the bus within host_timeout (3 s): start "
                                  "`hipode-launch"),
            std::string::npos) << h2.stderr_text();
  expect_no_stage_running(read_json(logs + "/h2/summary.json"));
}
