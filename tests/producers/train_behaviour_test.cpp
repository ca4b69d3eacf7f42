// hipode-train-behaviour as a user runs it: a run stopped by SIGTERM (exit 4) and started again with
// the same command ends with the same checkpoint, evaluations and actor files as a run never
// stopped; returns.png is drawn; a resume with other settings is refused. Small nets so the test
// takes seconds; the resume logic is the same at any size.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "support/process.hpp"
#include "support/stages.hpp"

namespace fs = std::filesystem;
using hipode::testing::bin;
using hipode::testing::make_log_dir;
using hipode::testing::Process;
using hipode::testing::test_name;
using nlohmann::json;
using namespace std::chrono_literals;

namespace {

std::vector<std::string> train_args(const std::string& out, const std::string& seed = "3") {
  return {"--task",       "hopper", "--out",        out,   "--steps",        "20000", "--seed", seed,
          "--eval-every", "2000",   "--eval-episodes", "2", "--checkpoint-every", "1000", "--start-steps", "1000",
          "--update-after", "500",  "--hidden",     "32,32", "--batch",        "32"};
}

std::string file_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines_of(const fs::path& path) {
  std::vector<std::string> lines;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// metrics.jsonl without the wall-clock fields (time, steps/s), which differ between any two runs.
std::vector<json> metrics_without_clock(const fs::path& path) {
  std::vector<json> out;
  for (const std::string& line : lines_of(path)) {
    json j = json::parse(line);
    j.erase("time");
    j.erase("env_steps_per_s");
    out.push_back(j);
  }
  return out;
}

}  // namespace

TEST(TrainBehaviour, InterruptedRunResumesToTheUninterruptedResult) {
  const std::string logs = make_log_dir(test_name()), straight = logs + "/straight", resumed = logs + "/resumed";
  fs::remove_all(straight);
  fs::remove_all(resumed);
  Process whole(bin("hipode-train-behaviour"), train_args(straight), logs, "straight");
  ASSERT_EQ(whole.wait(300s).value_or(-1), 0) << whole.stderr_text();

  Process first(bin("hipode-train-behaviour"), train_args(resumed), logs, "first");
  // Stop it after its first evaluation (step 2000 of 20000), mid-run.
  const auto deadline = std::chrono::steady_clock::now() + 120s * hipode::testing::time_scale();
  while (first.running() && lines_of(resumed + "/metrics.jsonl").empty() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(5ms);
  first.kill(SIGTERM);
  ASSERT_EQ(first.wait(60s).value_or(-1), 4) << "not interrupted mid-run: " << first.stderr_text();
  EXPECT_NE(first.stderr_text().find("run again with the same options to resume"), std::string::npos);
  ASSERT_LT(lines_of(resumed + "/actors/index.csv").size(), lines_of(straight + "/actors/index.csv").size());

  Process second(bin("hipode-train-behaviour"), train_args(resumed), logs, "second");
  ASSERT_EQ(second.wait(300s).value_or(-1), 0) << second.stderr_text();
  EXPECT_NE(second.stderr_text().find("resumed"), std::string::npos) << second.stderr_text();

  EXPECT_EQ(file_text(straight + "/checkpoint.ckpt"), file_text(resumed + "/checkpoint.ckpt"))
      << "the resumed run's final checkpoint differs";
  EXPECT_EQ(metrics_without_clock(straight + "/metrics.jsonl"), metrics_without_clock(resumed + "/metrics.jsonl"));
  const auto index = lines_of(straight + "/actors/index.csv");
  EXPECT_EQ(index, lines_of(resumed + "/actors/index.csv"));
  ASSERT_EQ(index.size(), 11u) << "header and 10 evaluations";
  for (size_t i = 1; i < index.size(); ++i) {
    const std::string name = index[i].substr(index[i].rfind(',') + 1);
    EXPECT_EQ(file_text(straight + "/actors/" + name), file_text(resumed + "/actors/" + name)) << name;
  }
  EXPECT_GT(fs::file_size(resumed + "/returns.png"), 1000u);

  Process other(bin("hipode-train-behaviour"), train_args(resumed, "4"), logs, "other-seed");
  EXPECT_EQ(other.wait(60s).value_or(-1), 1);
  EXPECT_NE(other.stderr_text().find("describes another run"), std::string::npos) << other.stderr_text();
}
