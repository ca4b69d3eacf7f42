// launch::PipelineRunner in the test's own process (hipode-launch is its command line): stages
// that are small shell commands (bus: false, no DDS), so each test shows one rule of the runner
// (dependency order, results, restarts, a failure stopping the rest, a stop request, refusals, the
// chart of every learner's curve, the progress redrawn in place).
#include "pipeline_runner.hpp"

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>
#include <thread>

#include "support/process.hpp"
#include "support/progress_output.hpp"
#include "support/stages.hpp"

namespace hipode::launch {
namespace {

namespace fs = std::filesystem;
using hipode::testing::make_log_dir;
using hipode::testing::test_name;

// A stage that runs `script` with /bin/sh.
Stage shell_stage(const std::string& name, const std::string& script, std::vector<Dependency> after = {}) {
  Stage s;
  s.name = name;
  s.role = "tool";
  s.exe = "/bin/sh";
  s.vendor = "-";
  s.args = {"-c", script};
  s.after = std::move(after);
  s.bus = false;
  return s;
}

Pipeline pipeline_in(const std::string& run_dir, std::vector<Stage> stages) {
  Pipeline p;
  p.name = "runner-test";
  p.run_dir = run_dir;
  p.progress_every_s = 0;
  p.grace_s = 2;
  p.stages = std::move(stages);
  return p;
}

RunnerConfig no_bus() { return RunnerConfig{.description = "", .bin_dir = "/nonexistent", .host = "", .no_bus = true}; }

const nlohmann::json& stage_of(const RunReport& report, const std::string& name) {
  for (const auto& s : report.summary.at("stages"))
    if (s.at("name") == name) return s;
  throw std::runtime_error("no stage " + name + " in the summary");
}

TEST(PipelineRunner, StartsStagesInDependencyOrderAndSummarizesTheirResults) {
  const std::string dir = make_log_dir(test_name());
  const std::string made = dir + "/made";
  PipelineRunner runner(
      pipeline_in(dir, {shell_stage("use", "test -f " + made + " && echo '{\"rows\": 7, \"ok\": true}'",
                                    {{.stage = "make", .until_done = true}}),
                        shell_stage("make", "sleep 0.3; touch " + made + "; echo '{\"transitions\": 3}'")}),
      no_bus());
  const StopRequest stop;
  const RunReport report = runner.run(stop);
  EXPECT_EQ(report.exit_code, 0) << report.message;
  EXPECT_EQ(report.result, "ok");
  EXPECT_EQ(stage_of(report, "make").at("result").at("transitions"), 3);
  EXPECT_EQ(stage_of(report, "use").at("result").at("rows"), 7) << "use ran only once make had made its file";
  EXPECT_EQ(stage_of(report, "use").at("state"), "exited 0");
  EXPECT_TRUE(fs::exists(dir + "/summary.json"));
  EXPECT_TRUE(fs::exists(dir + "/summary.md"));
  EXPECT_TRUE(fs::exists(dir + "/logs/use.out"));
}

TEST(PipelineRunner, RestartsAFailedStageByItsPolicyAndKeepsTheFailedRunsLogs) {
  const std::string dir = make_log_dir(test_name());
  const std::string count = dir + "/tries";
  // Fails on its first two runs, succeeds on the third.
  Stage flaky = shell_stage("flaky", "echo x >> " + count + "; test $(wc -l < " + count +
                                         ") -ge 3 || { echo 'not yet' >&2; exit 5; }; echo '{\"ok\": true}'");
  flaky.restart = {.on_failure = true, .tries = 3, .backoff_s = 0.05};
  PipelineRunner runner(pipeline_in(dir, {flaky}), no_bus());
  const StopRequest stop;
  const RunReport report = runner.run(stop);
  EXPECT_EQ(report.exit_code, 0) << report.message;
  EXPECT_EQ(stage_of(report, "flaky").at("restarts"), 2);
  for (const char* kept : {"/logs/flaky.err.1", "/logs/flaky.err.2"}) {
    std::ifstream in(dir + kept);
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line, "not yet") << kept;
  }
}

TEST(PipelineRunner, ARequiredStageThatFailsStopsTheOthersAndIsNamed) {
  const std::string dir = make_log_dir(test_name());
  PipelineRunner runner(pipeline_in(dir, {shell_stage("slow", "exec sleep 60"),
                                          shell_stage("broken", "echo 'no input' >&2; exit 3"),
                                          shell_stage("after-broken", "true", {{.stage = "broken", .until_done = true}})}),
                        no_bus());
  const StopRequest stop;
  const auto began = std::chrono::steady_clock::now();
  const RunReport report = runner.run(stop);
  EXPECT_LT(std::chrono::steady_clock::now() - began, std::chrono::seconds(30)) << "slow was not stopped";
  EXPECT_EQ(report.exit_code, 1);
  EXPECT_EQ(report.failed_stage, "broken");
  EXPECT_NE(report.message.find("no input"), std::string::npos) << report.message;
  EXPECT_EQ(stage_of(report, "slow").at("state"), "stopped, killed by SIGTERM");
  EXPECT_EQ(stage_of(report, "after-broken").at("state"), "not started");
}

TEST(PipelineRunner, AStopRequestEndsTheRunAsInterrupted) {
  const std::string dir = make_log_dir(test_name());
  PipelineRunner runner(pipeline_in(dir, {shell_stage("slow", "exec sleep 60")}), no_bus());
  StopRequest stop;
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    stop.request(SIGINT);
  });
  const RunReport report = runner.run(stop);
  stopper.join();
  EXPECT_EQ(report.exit_code, 4);
  EXPECT_EQ(report.result, "interrupted");
  EXPECT_EQ(report.message, "interrupted by SIGINT");
}

TEST(PipelineRunner, AMissingExecutableAndAHostOfNoHostsAreRefusedByName) {
  const std::string dir = make_log_dir(test_name());
  Stage missing = shell_stage("missing", "");
  missing.exe = dir + "/no-such-program";
  PipelineRunner runner(pipeline_in(dir, {missing}), no_bus());
  const StopRequest stop;
  const RunReport report = runner.run(stop);
  EXPECT_EQ(report.exit_code, 2);
  EXPECT_NE(report.message.find("stage 'missing': no executable " + dir + "/no-such-program"), std::string::npos)
      << report.message;
  RunnerConfig with_host = no_bus();
  with_host.host = "h1";
  with_host.description = "tiny.yaml";
  try {
    PipelineRunner refused(pipeline_in(dir, {shell_stage("a", "true")}), with_host);
    ADD_FAILURE() << "a host for a pipeline without hosts was accepted";
  } catch (const PipelineError& e) {
    EXPECT_NE(std::string(e.what()).find("--host h1, but tiny.yaml has no hosts"), std::string::npos) << e.what();
  }
}

// A learner as a shell command: its run folder as hipode-learn writes it (evaluations.csv,
// config.json) and its JSON result naming the folder.
Stage learner_stage(const std::string& name, const std::string& run_dir, const std::string& synthetic_streams,
                    const std::string& scores) {
  const std::string script =
      "mkdir -p " + run_dir + " && printf 'step,return_mean,return_std,normalized,best_normalized,real_seen,"
      "synthetic_seen\\n" + scores + "' > " + run_dir + "/evaluations.csv && echo '{\"algo\": \"td3bc\", \"task\": "
      "\"hopper\", \"synthetic_streams\": " + synthetic_streams + "}' > " + run_dir +
      "/config.json && echo '{\"algo\": \"td3bc\", \"last_score\": 3, \"run_dir\": \"" + run_dir + "\"}'";
  return shell_stage(name, script);
}

TEST(PipelineRunner, DrawsEveryLearnersCurveOnOneChartAndNamesItInTheSummary) {
  const std::string dir = make_log_dir(test_name());
  PipelineRunner runner(
      pipeline_in(dir, {learner_stage("learn/real", dir + "/learn/real", "[]", "100,1,0,2.5,2.5,10,0\\n200,1,0,4,4,10,0\\n"),
                        learner_stage("learn/mixed", dir + "/learn/mixed", "[\"synthetic\"]",
                                      "100,1,0,3,3,10,5\\n200,1,0,6,6,10,5\\n"),
                        learner_stage("learn/none-yet", dir + "/learn/none-yet", "[]", ""),
                        shell_stage("record", "echo '{\"rows\": 7}'")}),
      no_bus());
  const StopRequest stop;
  ::testing::internal::CaptureStdout();
  const RunReport report = runner.run(stop);
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(report.exit_code, 0) << report.message;
  EXPECT_TRUE(fs::exists(dir + "/learning_curves.png"));
  const nlohmann::json& curves = report.summary.at("learning_curves");
  EXPECT_EQ(curves.at("png"), dir + "/learning_curves.png");
  EXPECT_EQ(curves.at("learners"), (nlohmann::json{"learn/real", "learn/mixed"})) << "a learner without evaluations is left out";
  std::ifstream md_in(dir + "/summary.md");
  const std::string md((std::istreambuf_iterator<char>(md_in)), std::istreambuf_iterator<char>());
  EXPECT_NE(md.find("Learning curves of every learner (2): [learning_curves.png](learning_curves.png)"), std::string::npos) << md;
  EXPECT_NE(out.find("learning curves: " + dir + "/learning_curves.png (2 learners)"), std::string::npos) << out;
}

TEST(PipelineRunner, NoLearnerNoLearningCurves) {
  const std::string dir = make_log_dir(test_name());
  PipelineRunner runner(pipeline_in(dir, {shell_stage("record", "echo '{\"rows\": 7}'")}), no_bus());
  const StopRequest stop;
  const RunReport report = runner.run(stop);
  ASSERT_EQ(report.exit_code, 0) << report.message;
  EXPECT_TRUE(report.summary.at("learning_curves").is_null());
  EXPECT_FALSE(fs::exists(dir + "/learning_curves.png"));
}

// In place (hipode-launch --progress tty), here into a string in place of stderr: every redraw
// goes up over exactly the table drawn before it, the launcher's messages are printed above the
// tables, never inside one, and the last table, left on screen, shows how every stage ended.
TEST(PipelineRunner, InPlaceProgressRedrawsOneTableWithMessagesAboveIt) {
  const std::string dir = make_log_dir(test_name());
  Pipeline p = pipeline_in(dir, {shell_stage("slow", "sleep 1; echo '{\"rows\": 1}'"),
                                 shell_stage("after", "echo '{\"rows\": 2}'", {{.stage = "slow", .until_done = true}})});
  p.progress_every_s = 0.1;
  RunnerConfig config = no_bus();
  config.progress_in_place = true;
  PipelineRunner runner(std::move(p), config);
  const StopRequest stop;
  std::ostringstream err;
  std::streambuf* const stderr_buffer = std::cerr.rdbuf(err.rdbuf());
  const RunReport report = runner.run(stop);
  std::cerr.rdbuf(stderr_buffer);
  ASSERT_EQ(report.exit_code, 0) << report.message;
  const std::string text = err.str();
  const testing::InPlaceOutput drawn = testing::split_in_place(text);
  ASSERT_GE(drawn.cleared.size(), 3u) << text;
  for (size_t i = 0; i < drawn.cleared.size(); ++i) {
    const std::vector<std::string>& table = drawn.cleared[i];
    ASSERT_EQ(table.size(), drawn.counts[i]) << "went up over more lines than were written: " << text;
    EXPECT_EQ(table.front().rfind("== runner-test at ", 0), 0u) << "went up over more or less than the table: " << text;
    for (const std::string& line : table)
      EXPECT_EQ(line.find("hipode-launch:"), std::string::npos) << "a message inside a table: " << text;
  }
  const std::string& last = drawn.after_last_clear;
  const size_t final_table = last.find("== runner-test at ");
  ASSERT_NE(final_table, std::string::npos) << text;
  EXPECT_NE(last.find(", ok ==", final_table), std::string::npos) << last;
  for (const char* stage : {"slow", "after"})
    EXPECT_TRUE(std::regex_search(last.substr(final_table),
                                  std::regex(std::string(stage) + " +- +[0-9]+ +exited 0 +[0-9]+ +\\[#{10}\\] 100%")))
        << last;
  EXPECT_LT(text.find("hipode-launch: started after"), text.rfind("== runner-test at ")) << "messages above the last table";
}

}  // namespace
}  // namespace hipode::launch
