// dashboard::load_run_folder (consumers/dashboard/run_folder.hpp) on folders written here: an
// experiment's learner records grouped over seeds, hipode-launch run folders, bad files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "dashboard/run_folder.hpp"
#include "support/process.hpp"

using namespace hipode;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

void write(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

json record(const std::string& condition, int seed, std::vector<std::pair<int, double>> curve) {
  json evaluations = json::array();
  for (auto [step, score] : curve) evaluations.push_back({{"step", step}, {"score", score}, {"return_mean", 1.0}});
  return {{"kind", "learn"}, {"dataset", "hopper-medium-replay"}, {"learner", "td3bc"}, {"condition", condition},
          {"seed", seed}, {"evaluations", evaluations}};
}

const json& group(const json& state, const std::string& label) {
  for (const auto& g : state.at("groups"))
    if (g.at("label") == label) return g;
  throw std::runtime_error("no group " + label + " in " + state.dump());
}

}  // namespace

TEST(RunFolder, ExperimentRecordsAreGroupedOverSeedsWithMeanAndOneStdBand) {
  const fs::path dir = hipode::testing::make_log_dir("RunFolder.Experiment") + "/results";
  fs::remove_all(dir);
  write(dir / "hopper-medium-replay/td3bc/real/s0.json", record("real", 0, {{10, 1.0}, {20, 3.0}}).dump());
  write(dir / "hopper-medium-replay/td3bc/real/s1.json", record("real", 1, {{10, 3.0}, {20, 5.0}}).dump());
  write(dir / "hopper-medium-replay/td3bc/real/s2.json", record("real", 2, {{10, 5.0}, {20, 10.0}}).dump());
  write(dir / "hopper-medium-replay/td3bc/hipode/s0.json", record("hipode", 0, {{10, 2.0}, {20, 4.0}}).dump());
  write(dir / "hopper-medium-replay/real-fidelity.json", R"({"kind": "dataset", "file_xxh3": "x"})");
  write(dir / "hopper-medium-replay/td3bc/hipode/s1.json", R"({"kind": "learn", "evaluations": [)");  // truncated
  const json state = dashboard::load_run_folder(dir.string());
  EXPECT_EQ(state.at("mode"), "run");
  EXPECT_EQ(state.at("kind"), "experiment results");
  ASSERT_EQ(state.at("groups").size(), 2u);
  const json& real = group(state, "hopper-medium-replay td3bc real");
  EXPECT_EQ(real.at("seeds"), 3);
  EXPECT_EQ(real.at("augmented"), false);
  EXPECT_EQ(real.at("mean"), json::parse("[[10, 3.0], [20, 6.0]]"));
  // sample std at step 10 of {1, 3, 5}: 2
  EXPECT_DOUBLE_EQ(real.at("band").at(0).at(1).get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(real.at("band").at(0).at(2).get<double>(), 5.0);
  EXPECT_DOUBLE_EQ(real.at("last_mean").get<double>(), 6.0);
  EXPECT_NEAR(real.at("last_std").get<double>(), std::sqrt(13.0), 1e-12);  // {3, 5, 10}
  EXPECT_DOUBLE_EQ(real.at("best_mean").get<double>(), 6.0);
  const json& hipode = group(state, "hopper-medium-replay td3bc hipode");
  EXPECT_EQ(hipode.at("seeds"), 1);
  EXPECT_EQ(hipode.at("augmented"), true);
  // The truncated record is named, not silently skipped.
  ASSERT_EQ(state.at("notes").size(), 1u);
  EXPECT_NE(state.at("notes").at(0).get<std::string>().find("hipode/s1.json: not a JSON object"), std::string::npos);
}

TEST(RunFolder, LaunchRunFoldersShowTheirStagesAndLearnersOfOneNameAreOneGroup) {
  const fs::path dir = hipode::testing::make_log_dir("RunFolder.Launch") + "/runs";
  fs::remove_all(dir);
  auto summary = [](double last) {
    json learner{{"name", "learn/td3bc-hipode"}, {"role", "consumer"}, {"vendor", "fastdds"}, {"exit_code", 0},
                 {"result", {{"synthetic_received", 500}, {"evaluations", {{{"step", 100}, {"score", last}}}}}}};
    json produce{{"name", "produce"}, {"role", "producer"}, {"vendor", "fastdds"}, {"exit_code", 0}, {"result", nullptr}};
    return json{{"pipeline", "tiny"}, {"stages", {produce, learner}}}.dump();
  };
  write(dir / "a/summary.json", summary(2.0));
  {
    const json one = dashboard::load_run_folder((dir / "a").string());
    EXPECT_EQ(one.at("kind"), "pipeline runs");
    EXPECT_EQ(one.at("components").size(), 2u) << "one run: its stages are drawn";
    EXPECT_EQ(group(one, "learn/td3bc-hipode").at("augmented"), true);
  }
  write(dir / "b/summary.json", summary(4.0));
  const json two = dashboard::load_run_folder(dir.string());
  const json& g = group(two, "learn/td3bc-hipode");
  EXPECT_EQ(g.at("seeds"), 2);
  EXPECT_DOUBLE_EQ(g.at("last_mean").get<double>(), 3.0);
  EXPECT_TRUE(two.at("components").empty()) << "several runs: no one graph";
}

TEST(RunFolder, AFolderWithoutRunsOrNoFolderIsAnErrorSayingWhatWasLookedFor) {
  const fs::path dir = hipode::testing::make_log_dir("RunFolder.Empty") + "/nothing";
  fs::create_directories(dir);
  write(dir / "notes.json", R"({"kind": "dataset"})");
  try {
    dashboard::load_run_folder(dir.string());
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no run in it (looked for hipode-launch's summary.json"), std::string::npos) << e.what();
  }
  EXPECT_THROW(dashboard::load_run_folder((dir / "missing").string()), std::runtime_error);
}
