// hipode-experiment: descriptions and plans in process, the report on hand-made records, and a
// tiny experiment as whole processes (real datasets from the recipes at 1/200 size, a real
// augmenter and real learners on files): run, stopped mid-way, run again without redoing
// anything, reported.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "experiment.hpp"
#include "report.hpp"
#include "runner.hpp"
#include "runtime/build_info.hpp"
#include "runtime/build_stamp.hpp"
#include "runtime/child_process.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"

using namespace hipode;
using namespace hipode::testing;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string kExperiment = bin("hipode-experiment");

// The job of a plan by its id.
const experiment::Job& job_of(const std::vector<experiment::Job>& jobs, const std::string& id) {
  const auto it = std::find_if(jobs.begin(), jobs.end(), [&](const experiment::Job& j) { return j.id == id; });
  if (it == jobs.end()) throw std::runtime_error("no job " + id);
  return *it;
}

std::string write_description(const std::string& dir, const std::string& text) {
  fs::create_directories(dir);
  const std::string path = dir + "/experiment.yaml";
  std::ofstream(path) << text;
  return path;
}

// Two datasets, two conditions, a learner on one dataset only, two seeds.
const char* kSmall = R"(name: small
datasets: [hopper-random, walker2d-medium-replay]
conditions:
  real: {}
  hipode: {augment: [--candidates, "4"]}
learners:
  td3bc: {algo: td3bc}
  iql: {algo: iql, args: [--iql-beta, "3"], datasets: [walker2d-medium-replay]}
seeds: [3, 7]
budget: {learn_steps: 1000, eval_every: 500, augment_steps: 100}
)";

// A TD3+BC record written by hand: evaluations score - 2 and score + 2, so its last-5 mean is score.
void write_learn_record(const experiment::Experiment& e, const std::string& dataset, const std::string& condition,
                        int seed, double score) {
  const json evaluations = json::array({{{"step", 500}, {"score", score - 2}}, {{"step", 1000}, {"score", score + 2}}});
  const json r{{"experiment", e.name}, {"kind", "learn"}, {"dataset", dataset}, {"learner", "td3bc"},
               {"condition", condition}, {"seed", seed}, {"commit", "abc"}, {"train_seconds", 30.0},
               {"eval_seconds", 6.0}, {"evaluations", evaluations},
               {"summary", experiment::summarize_evaluations(evaluations)}};
  experiment::write_json_atomically(e.results_dir / dataset / "td3bc" / condition / ("s" + std::to_string(seed) + ".json"), r);
}

// The first start's log of a job that was stopped and resumed.
fs::path first_start_log(const experiment::Job& j) { return j.commands.at(0).stderr_path.string() + ".1"; }

std::string text_of(const fs::path& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The report of `e` written under dir/report; returns report.md's path.
fs::path write_test_report(const experiment::Experiment& e, const std::vector<experiment::Job>& jobs,
                           const std::string& dir, int resamples = 2000) {
  experiment::ReportOptions options;
  options.out_dir = dir + "/report";
  options.resamples = resamples;
  return experiment::write_report(e, jobs, options);
}

}  // namespace

TEST(ExperimentPlan, EveryJobInDatasetOrderWithItsNeedsAndCommand) {
  const std::string dir = make_log_dir(test_name());
  const auto e = experiment::load_experiment(write_description(dir, kSmall));
  const auto jobs = experiment::plan(e, "/bin-dir");
  // Per dataset: 1 dataset job, 1 augment job (hipode, one augmenter seed), learners x conditions x seeds.
  // hopper-random: td3bc 2 conditions x 2 seeds = 4; walker2d: (td3bc + iql) x 2 x 2 = 8.
  ASSERT_EQ(jobs.size(), 2u + 2u + 4u + 8u);
  EXPECT_EQ(jobs[0].id, "dataset/hopper-random");
  EXPECT_EQ(jobs[1].id, "augment/hopper-random/hipode/a0");
  EXPECT_EQ(jobs[2].id, "learn/hopper-random/td3bc/real/s3");
  EXPECT_EQ(jobs[3].id, "learn/hopper-random/td3bc/hipode/s3");
  EXPECT_EQ(jobs[4].id, "learn/hopper-random/td3bc/real/s7");  // seed-major: a finished seed compares all conditions
  EXPECT_EQ(jobs[6].id, "dataset/walker2d-medium-replay");
  EXPECT_EQ(jobs[1].needs, std::vector<std::string>{"dataset/hopper-random"});
  EXPECT_EQ(jobs[3].needs, (std::vector<std::string>{"dataset/hopper-random", "augment/hopper-random/hipode/a0"}));
  EXPECT_EQ(jobs[2].needs, std::vector<std::string>{"dataset/hopper-random"});
  EXPECT_EQ(jobs[3].record, fs::path("results/small/hopper-random/td3bc/hipode/s3.json"));
  const auto& argv = jobs[3].commands.at(0).argv;
  EXPECT_EQ(argv[0], "/bin-dir/hipode-learn");
  auto after = [&](const std::string& option) {
    const auto it = std::find(argv.begin(), argv.end(), option);
    return it == argv.end() || it + 1 == argv.end() ? std::string("<missing>") : *(it + 1);
  };
  EXPECT_EQ(after("--real-file"), "data/hopper-random.hdf5");
  EXPECT_EQ(after("--synthetic-file"), "work/small/synthetic/hopper-random/hipode-a0.hdf5");
  EXPECT_EQ(after("--synthetic-share"), "0.1");
  EXPECT_EQ(after("--synthetic-amount"), "0.5");
  EXPECT_EQ(after("--seed"), "3");
  EXPECT_EQ(after("--steps"), "1000");
  const auto& aug = jobs[1].commands.at(0).argv;
  EXPECT_NE(std::find(aug.begin(), aug.end(), "--candidates"), aug.end());
  EXPECT_EQ(std::find(jobs[2].commands[0].argv.begin(), jobs[2].commands[0].argv.end(), "--synthetic-file"),
            jobs[2].commands[0].argv.end())
      << "real only reads no synthetic file";
  const auto& iql = jobs.back().commands.at(0).argv;
  EXPECT_NE(std::find(iql.begin(), iql.end(), "--iql-beta"), iql.end());
  // Overrides for quick tries.
  const auto quick = experiment::load_experiment(dir + "/experiment.yaml",
                                                 {"name=quick", "seeds=[1]", "budget.learn_steps=50", "dataset_scale=0.01"});
  EXPECT_EQ(quick.work_dir, fs::path("work/quick"));
  EXPECT_EQ(quick.budget.learn_steps, 50);
  EXPECT_EQ(quick.dataset_file("hopper-random"), fs::path("data/hopper-random-x0.01.hdf5"));
  EXPECT_EQ(experiment::plan(quick, "/b").size(), 2u + 2u + 2u + 4u);
}

// `order: conditions`: every seed of one condition before the next, each synthetic file just before
// the first run that reads it; the same jobs, with the same ids and commands, as seed by seed.
TEST(ExperimentPlan, ConditionByConditionRunsEverySeedOfOneConditionAfterItsFile) {
  const std::string dir = make_log_dir(test_name());
  const std::string text = R"(name: sweep
datasets: [hopper-random]
conditions:
  real: {}
  hipode: {augment: []}
  share: {synthetic_from: hipode, synthetic_share: 0.3}
  nov: {augment: [--selection, random]}
learners: {td3bc: {algo: td3bc}}
seeds: [0, 1]
)";
  const auto seed_major = experiment::plan(experiment::load_experiment(write_description(dir, text)), "/b");
  const auto by_condition =
      experiment::plan(experiment::load_experiment(write_description(dir, text + "order: conditions\n")), "/b");
  std::vector<std::string> ids;
  for (const auto& j : by_condition) ids.push_back(j.id);
  EXPECT_EQ(ids, (std::vector<std::string>{
                     "dataset/hopper-random", "learn/hopper-random/td3bc/real/s0", "learn/hopper-random/td3bc/real/s1",
                     "augment/hopper-random/hipode/a0", "learn/hopper-random/td3bc/hipode/s0",
                     "learn/hopper-random/td3bc/hipode/s1", "learn/hopper-random/td3bc/share/s0",
                     "learn/hopper-random/td3bc/share/s1", "augment/hopper-random/nov/a0",
                     "learn/hopper-random/td3bc/nov/s0", "learn/hopper-random/td3bc/nov/s1"}));
  ASSERT_EQ(seed_major.size(), by_condition.size());
  EXPECT_EQ(seed_major[2].id, "augment/hopper-random/nov/a0") << "seed by seed: every file first";
  EXPECT_EQ(seed_major[3].id, "learn/hopper-random/td3bc/real/s0");
  for (const auto& j : by_condition) {
    const auto& same = job_of(seed_major, j.id);
    EXPECT_EQ(j.needs, same.needs) << j.id;
    ASSERT_EQ(j.commands.size(), same.commands.size()) << j.id;
    for (std::size_t k = 0; k < j.commands.size(); ++k) EXPECT_EQ(j.commands[k].argv, same.commands[k].argv) << j.id;
  }
}

// Seeds added to one cell after the answer: their runs come after every other job, cell by cell
// and seed-major, marked as more seeds; the rest of the plan is as without them.
TEST(ExperimentPlan, MoreSeedsRunLastAndAreMarked) {
  const std::string dir = make_log_dir(test_name());
  const auto plain = experiment::plan(experiment::load_experiment(write_description(dir, kSmall)), "/b");
  const auto e = experiment::load_experiment(write_description(
      dir, std::string(kSmall) + "more_seeds: {seeds: [9, 11], cells: [{learner: iql, dataset: walker2d-medium-replay}]}\n"));
  ASSERT_TRUE(e.more_seeds);
  EXPECT_TRUE(e.is_more_seed(9));
  EXPECT_FALSE(e.is_more_seed(7));
  const auto jobs = experiment::plan(e, "/b");
  ASSERT_EQ(jobs.size(), plain.size() + 2u * 2u) << "two seeds x two conditions of one cell";
  for (std::size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(jobs[i].id, plain[i].id);
    EXPECT_EQ(jobs[i].commands.at(0).argv, plain[i].commands.at(0).argv);
    EXPECT_FALSE(jobs[i].more_seed) << jobs[i].id;
  }
  const std::vector<std::string> added{"learn/walker2d-medium-replay/iql/real/s9", "learn/walker2d-medium-replay/iql/hipode/s9",
                                       "learn/walker2d-medium-replay/iql/real/s11",
                                       "learn/walker2d-medium-replay/iql/hipode/s11"};
  for (std::size_t k = 0; k < added.size(); ++k) {
    const auto& j = jobs[plain.size() + k];
    EXPECT_EQ(j.id, added[k]);
    EXPECT_TRUE(j.more_seed) << j.id;
  }
  const auto& hipode_s9 = jobs[plain.size() + 1];
  EXPECT_EQ(hipode_s9.needs, (std::vector<std::string>{"dataset/walker2d-medium-replay",
                                                       "augment/walker2d-medium-replay/hipode/a0"}));
  EXPECT_EQ(hipode_s9.record, fs::path("results/small/walker2d-medium-replay/iql/hipode/s9.json"));
  const auto& argv = hipode_s9.commands.at(0).argv;
  EXPECT_EQ(*(std::find(argv.begin(), argv.end(), "--seed") + 1), "9");
  EXPECT_NE(std::find(argv.begin(), argv.end(), "--iql-beta"), argv.end()) << "the learner's own options";
  // Status counts them as a block of their own.
  const auto s = experiment::experiment_status(e, jobs);
  ASSERT_EQ(s.blocks.size(), 3u);
  EXPECT_EQ(s.blocks[2].name, "more-seeds");
  EXPECT_EQ(s.blocks[2].total, 4u);
  EXPECT_EQ(s.blocks[1].total, 1u + 1u + 8u) << "walker2d-medium-replay's own block is unchanged";
  // Blocks are whole one after the other, the last when the whole experiment is.
  EXPECT_GT(s.blocks[0].eta_seconds, 0.0);
  EXPECT_GT(s.blocks[1].eta_seconds, s.blocks[0].eta_seconds);
  EXPECT_GT(s.blocks[2].eta_seconds, s.blocks[1].eta_seconds);
  EXPECT_DOUBLE_EQ(s.blocks[2].eta_seconds, s.eta_seconds);
}

// More seeds of some conditions alone (more_seeds.conditions): the others get no more seed and
// no file of their own; a condition that reads another's file brings that file.
TEST(ExperimentPlan, MoreSeedsCanRunSomeConditionsAlone) {
  const std::string dir = make_log_dir(test_name());
  const std::string three = std::string(kSmall) +
                            "more_seeds: {seeds: [9], augment_seeds: [1], conditions: [share, real], cells: "
                            "[{learner: td3bc, dataset: hopper-random}]}\n";
  std::string text = three;
  text.replace(text.find("learners:\n"), 10,
               "  nov: {augment: [--selection, random]}\n  share: {synthetic_from: nov, synthetic_share: 0.3}\nlearners:\n");
  const auto e = experiment::load_experiment(write_description(dir, text));
  ASSERT_TRUE(e.more_seeds);
  EXPECT_EQ(e.more_seeds->conditions, (std::vector<std::string>{"real", "share"})) << "the description's order";
  const auto jobs = experiment::plan(e, "/b");
  std::vector<std::string> more;
  for (const auto& j : jobs)
    if (j.more_seed) more.push_back(j.id);
  EXPECT_EQ(more, (std::vector<std::string>{"augment/hopper-random/nov/a1", "learn/hopper-random/td3bc/real/s9",
                                            "learn/hopper-random/td3bc/share/s9"}));
  const auto& share = job_of(jobs, "learn/hopper-random/td3bc/share/s9");
  EXPECT_EQ(share.needs.back(), "augment/hopper-random/nov/a1");
  // The rule for more seeds needs the goal's two conditions among them.
  const std::string with_goal = std::string(kSmall) + "goal: {treatment: hipode, control: real}\n" +
                                "more_seeds: {seeds: [9], conditions: [hipode], cells: [{learner: td3bc, dataset: "
                                "hopper-random}]}\n";
  try {
    experiment::load_experiment(write_description(dir, with_goal));
    ADD_FAILURE() << "a goal without its control was accepted";
  } catch (const experiment::ExperimentError& ex) {
    EXPECT_NE(std::string(ex.what()).find("more_seeds.conditions: the goal's 'real' is missing"), std::string::npos)
        << ex.what();
  }
}

// More seeds on synthetic files of their own (more_seeds.augment_seeds): those files are made once
// per dataset and condition after the required grid, each just before the first cell that reads it,
// and only the more seeds use them.
TEST(ExperimentPlan, MoreSeedsCanHaveSyntheticFilesOfTheirOwn) {
  const std::string dir = make_log_dir(test_name());
  const auto plain = experiment::plan(experiment::load_experiment(write_description(dir, kSmall)), "/b");
  const auto e = experiment::load_experiment(write_description(
      dir, std::string(kSmall) + "more_seeds: {seeds: [9, 11, 13], augment_seeds: [1, 0], cells: [{learner: iql, "
                                 "dataset: walker2d-medium-replay}, {learner: td3bc, dataset: walker2d-medium-replay}]}\n"));
  const auto jobs = experiment::plan(e, "/b");
  // One new file (hipode a1 of walker2d; a0 exists), then 2 cells x 3 seeds x 2 conditions.
  ASSERT_EQ(jobs.size(), plain.size() + 1u + 12u);
  for (std::size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(jobs[i].id, plain[i].id);
    EXPECT_EQ(jobs[i].commands.at(0).argv, plain[i].commands.at(0).argv) << "the required grid is unchanged";
  }
  const auto& file = jobs[plain.size()];
  EXPECT_EQ(file.id, "augment/walker2d-medium-replay/hipode/a1");
  EXPECT_TRUE(file.more_seed);
  EXPECT_EQ(file.needs, (std::vector<std::string>{"dataset/walker2d-medium-replay"}));
  const auto& argv = file.commands.at(0).argv;
  EXPECT_EQ(*(std::find(argv.begin(), argv.end(), "--seed") + 1), "1");
  EXPECT_NE(std::find(argv.begin(), argv.end(), "--candidates"), argv.end()) << "the condition's own options";
  // Seeds 9, 11, 13 take augment seeds 1, 0, 1 in turn.
  auto needs_of = [&](const std::string& id) {
    const auto it = std::find_if(jobs.begin(), jobs.end(), [&](const experiment::Job& j) { return j.id == id; });
    EXPECT_NE(it, jobs.end()) << id;
    return it == jobs.end() ? std::vector<std::string>{} : it->needs;
  };
  EXPECT_EQ(needs_of("learn/walker2d-medium-replay/td3bc/hipode/s9").back(), "augment/walker2d-medium-replay/hipode/a1");
  EXPECT_EQ(needs_of("learn/walker2d-medium-replay/td3bc/hipode/s11").back(), "augment/walker2d-medium-replay/hipode/a0");
  EXPECT_EQ(needs_of("learn/walker2d-medium-replay/iql/hipode/s13").back(), "augment/walker2d-medium-replay/hipode/a1");
  EXPECT_EQ(needs_of("learn/walker2d-medium-replay/td3bc/real/s9").size(), 1u) << "real only needs no file";
  const auto s = experiment::experiment_status(e, jobs);
  ASSERT_EQ(s.blocks.size(), 3u);
  EXPECT_EQ(s.blocks[2].total, 13u) << "the file counts with the more seeds";

  // Cells of two datasets: each cell's new files just before its own runs.
  const auto two = experiment::plan(
      experiment::load_experiment(write_description(
          dir, std::string(kSmall) + "more_seeds: {seeds: [9], augment_seeds: [1], cells: [{learner: td3bc, dataset: "
                                     "hopper-random}, {learner: iql, dataset: walker2d-medium-replay}]}\n")),
      "/b");
  std::vector<std::string> added;
  for (std::size_t i = plain.size(); i < two.size(); ++i) added.push_back(two[i].id);
  EXPECT_EQ(added, (std::vector<std::string>{
                       "augment/hopper-random/hipode/a1", "learn/hopper-random/td3bc/real/s9",
                       "learn/hopper-random/td3bc/hipode/s9", "augment/walker2d-medium-replay/hipode/a1",
                       "learn/walker2d-medium-replay/iql/real/s9", "learn/walker2d-medium-replay/iql/hipode/s9"}));
}

// A condition can learn from another's file with settings of its own (a learner lever: the share,
// the amount), or make its own file with its own model steps; the rest take the budget's.
TEST(ExperimentPlan, AConditionCanShareAnothersFileAndHaveItsOwnBudget) {
  const std::string dir = make_log_dir(test_name());
  const auto e = experiment::load_experiment(write_description(dir, R"(name: levers
datasets: [hopper-medium]
conditions:
  real: {}
  hipode: {augment: []}
  share3: {synthetic_from: hipode, synthetic_share: 0.3}
  less: {synthetic_from: hipode, synthetic_amount: 0.25}
  steps: {augment: [], augment_steps: 40, synthetic_amount: 1.0}
learners: {td3bc: {algo: td3bc}}
seeds: [0]
budget: {learn_steps: 100, eval_every: 50, synthetic_share: 0.1, synthetic_amount: 0.5, augment_steps: 20}
)" + std::string("work_dir: ") + dir + "/work\nresults_dir: " + dir + "/results\n"));
  const auto jobs = experiment::plan(e, "/b");
  const auto job = [&](const std::string& id) -> const experiment::Job& { return job_of(jobs, id); };
  auto value_after = [](const experiment::Job& j, const std::string& option) {
    const auto& argv = j.commands.at(0).argv;
    const auto it = std::find(argv.begin(), argv.end(), option);
    return it == argv.end() || it + 1 == argv.end() ? std::string("(none)") : *(it + 1);
  };
  // Files for hipode and steps only: 1 dataset + 2 files + 5 learners.
  ASSERT_EQ(jobs.size(), 8u);
  EXPECT_EQ(std::count_if(jobs.begin(), jobs.end(),
                          [](const experiment::Job& j) { return j.kind == experiment::JobKind::kAugment; }),
            2);
  EXPECT_EQ(value_after(job("augment/hopper-medium/hipode/a0"), "--train-steps"), "20");
  EXPECT_EQ(value_after(job("augment/hopper-medium/steps/a0"), "--train-steps"), "40");
  const auto& share3 = job("learn/hopper-medium/td3bc/share3/s0");
  EXPECT_EQ(share3.needs.back(), "augment/hopper-medium/hipode/a0");
  EXPECT_EQ(value_after(share3, "--synthetic-file"), job("augment/hopper-medium/hipode/a0").data_file.string());
  EXPECT_EQ(value_after(share3, "--synthetic-share"), "0.3");
  EXPECT_EQ(value_after(share3, "--synthetic-amount"), "0.5");
  EXPECT_EQ(share3.run_dir.filename(), "s0");
  EXPECT_EQ(share3.run_dir.parent_path().filename(), "share3") << "its own run folder and record";
  EXPECT_EQ(value_after(job("learn/hopper-medium/td3bc/less/s0"), "--synthetic-amount"), "0.25");
  EXPECT_EQ(value_after(job("learn/hopper-medium/td3bc/hipode/s0"), "--synthetic-share"), "0.1");
  EXPECT_EQ(value_after(job("learn/hopper-medium/td3bc/steps/s0"), "--synthetic-amount"), "1");
  // What each file must hold: the most any of its learners takes.
  EXPECT_DOUBLE_EQ(e.synthetic_amount_taken_from("hipode"), 0.5);
  EXPECT_DOUBLE_EQ(e.synthetic_amount_taken_from("steps"), 1.0);
  // The report says which conditions depart from the budget.
  const std::string md = text_of(write_test_report(e, jobs, dir));
  EXPECT_NE(md.find("steps each. Conditions with settings of their own: share3 (learns from hipode's synthetic file, "
                    "synthetic share 0.3); less (learns from hipode's synthetic file, 0.25 synthetic per real); steps "
                    "(1 synthetic per real, augmenter models 40 steps).\n"),
            std::string::npos)
      << md;
}

// `run --skip-more-seeds` does the required grid alone (another experiment can run before the
// second look); `--only` narrows either.
TEST(ExperimentRun, SkipMoreSeedsLeavesTheSecondLookForLater) {
  const std::string dir = make_log_dir(test_name());
  const auto e = experiment::load_experiment(write_description(
      dir, std::string(kSmall) + "more_seeds: {seeds: [9], augment_seeds: [1], cells: [{learner: td3bc, dataset: "
                                 "walker2d-medium-replay}]}\nresults_dir: " + dir + "/results\nwork_dir: " + dir +
                                 "/work\n"));
  const auto jobs = experiment::plan(e, "/b");
  std::set<std::string> required, all;
  for (const auto& j : jobs) {
    all.insert(j.id);
    if (!j.more_seed) required.insert(j.id);
  }
  ASSERT_LT(required.size(), all.size());
  experiment::RunOptions options;
  EXPECT_EQ(experiment::jobs_to_do(jobs, options), all);
  options.skip_more_seeds = true;
  EXPECT_EQ(experiment::jobs_to_do(jobs, options), required);
  options.only = {"learn/walker2d-medium-replay/td3bc/hipode"};
  const auto some = experiment::jobs_to_do(jobs, options);
  EXPECT_TRUE(some.count("learn/walker2d-medium-replay/td3bc/hipode/s3")) << "a required seed";
  EXPECT_TRUE(some.count("augment/walker2d-medium-replay/hipode/a0")) << "what it needs";
  EXPECT_FALSE(some.count("learn/walker2d-medium-replay/td3bc/hipode/s9")) << "a more seed";
  EXPECT_FALSE(some.count("augment/walker2d-medium-replay/hipode/a1")) << "the more seeds' own file";
}

// A runner started in a checkout that differs from its commit says so at once, naming the files,
// since every record it writes will carry "-dirty"; in a clean one it says nothing of the kind.
TEST(ExperimentRun, ADirtyCheckoutIsSaidAtTheStart) {
  const std::string dir = make_log_dir(test_name());
  const std::string repo = dir + "/repo";
  // The results folder is in the checkout, as results/ is in hipode's: its report is tracked.
  fs::create_directories(repo + "/results/small");
  std::ofstream(repo + "/notes.txt") << "first\n";
  std::ofstream(repo + "/results/small/report.md") << "first\n";
  const std::string git = "git -C " + repo + " -c user.email=test@hipode -c user.name=test ";
  ASSERT_EQ(std::system((git + "init -q && " + git + "add notes.txt results && " + git + "commit -q -m first").c_str()), 0);
  const std::string description = write_description(
      dir, std::string(kSmall) + "results_dir: " + repo + "/results\nwork_dir: " + dir + "/work\ndata_dir: " + dir +
               "/data\n");
  auto runner_says = [&](const std::string& label) {
    Process runner(kExperiment, {"run", description, "--nice", "0", "--only", "no-such-job/"}, dir, label,
                   {"GIT_DIR=" + repo + "/.git", "GIT_WORK_TREE=" + repo});
    DumpOnFailure dump({&runner});
    EXPECT_EQ(runner.wait(60s), 0);
    return text_of(dir + "/" + label + ".out") + text_of(dir + "/" + label + ".err");
  };
  const std::string clean = runner_says("clean");
  EXPECT_NE(clean.find("jobs to do of"), std::string::npos) << clean;
  EXPECT_EQ(clean.find("differs from its commit"), std::string::npos) << clean;
  // A report rebuilt and not yet committed is no code: the records still name the commit.
  std::ofstream(repo + "/results/small/report.md") << "rebuilt\n";
  const std::string report_only = runner_says("report-only");
  EXPECT_EQ(report_only.find("differs from its commit"), std::string::npos) << report_only;
  std::ofstream(repo + "/notes.txt") << "changed\n";
  const std::string dirty = runner_says("dirty");
  EXPECT_NE(dirty.find("the checkout differs from its commit, so this runner's records will say "), std::string::npos)
      << dirty;
  EXPECT_NE(dirty.find(" M notes.txt"), std::string::npos) << dirty;
  EXPECT_EQ(dirty.find("report.md"), std::string::npos) << dirty;
}

// Programs built from a dirty work tree are said at the start too: here stand-ins that answer
// --version as a dirty build does.
TEST(ExperimentRun, ProgramsBuiltFromADirtyTreeAreSaidAtTheStart) {
  const std::string dir = make_log_dir(test_name());
  const std::string bin = dir + "/bin";
  fs::create_directories(bin);
  for (const char* program : {"hipode-make-datasets", "hipode-fidelity", "hipode-augment", "hipode-learn"}) {
    const std::string path = bin + "/" + program;
    std::ofstream(path) << "#!/bin/sh\necho \"$(basename \"$0\") commit 0123456789abcdef0123456789abcdef01234567-dirty, "
                           "portable-fma 3\"\n";
    fs::permissions(path, fs::perms::owner_all);
  }
  const std::string description = write_description(
      dir, std::string(kSmall) + "results_dir: " + dir + "/results\nwork_dir: " + dir + "/work\ndata_dir: " + dir +
               "/data\n");
  Process runner(kExperiment, {"run", description, "--nice", "0", "--only", "no-such-job/", "--bin-dir", bin}, dir,
                 "runner");
  DumpOnFailure dump({&runner});
  EXPECT_EQ(runner.wait(60s), 0);
  const std::string said = text_of(dir + "/runner.err");
  EXPECT_NE(said.find("programs built from a work tree that differed from its commit, so this runner's records will "
                      "say so: hipode-augment (0123456789abcdef0123456789abcdef01234567-dirty)"),
            std::string::npos)
      << said;
  EXPECT_NE(said.find("hipode-learn (0123456789abcdef0123456789abcdef01234567-dirty)"), std::string::npos) << said;
}

// Each program says what it was built from; one that cannot (an older build) is "unknown".
TEST(ExperimentRun, ProgramsSayWhatTheyWereBuiltFrom) {
  experiment::Job learn, other;
  learn.commands.push_back({{HIPODE_BIN_DIR "/hipode-learn", "--algo", "td3bc"}, {}, {}});
  other.commands.push_back({{"/bin/true"}, {}, {}});
  const json built_from = experiment::programs_built_from({learn, other, learn});
  EXPECT_EQ(built_from, json({{"hipode-learn", runtime::build_commit()}, {"true", "unknown"}}));
  EXPECT_GE(std::string(runtime::build_commit()).size(), 40u) << "a checkout's sha";
}

TEST(ExperimentPlan, EveryShippedDescriptionPlans) {
  size_t descriptions = 0;
  for (const auto& entry : fs::directory_iterator(HIPODE_EXPERIMENTS_DIR)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    ++descriptions;
    const auto e = experiment::load_experiment(entry.path().string());
    const auto jobs = experiment::plan(e, "/b");
    EXPECT_FALSE(jobs.empty());
  }
  EXPECT_GE(descriptions, 2u);
}

TEST(ExperimentPlan, BadDescriptionsAreRefusedNamingTheKey) {
  const std::string dir = make_log_dir(test_name());
  auto refused = [&](const std::string& text, const std::string& expected) {
    try {
      experiment::load_experiment(write_description(dir, text));
      ADD_FAILURE() << "accepted:\n" << text;
    } catch (const experiment::ExperimentError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("experiment.yaml"), std::string::npos) << e.what();
    }
  };
  const std::string base = "name: x\ndatasets: [hopper-random]\nconditions: {real: {}}\nlearners: {td3bc: {algo: td3bc}}\n";
  refused(base + "seeds: [0, 0]\n", "seed 0 twice");
  refused(base + "seeds: [0]\nbudget: {learn_step: 5}\n", "budget.learn_step");
  refused(base + "seeds: [0]\ncolour: red\n", "unknown key 'colour'");
  refused("name: x\ndatasets: [hopper]\nconditions: {real: {}}\nlearners: {a: {algo: td3bc}}\nseeds: [0]\n",
          "<task>-<kind>");
  refused("name: x\ndatasets: [hopper-random]\nconditions: {real: {}}\nlearners: {a: {algo: dqn}}\nseeds: [0]\n",
          "dqn");
  refused("name: x\ndatasets: [hopper-random]\nconditions: {real: {}}\n"
          "learners: {a: {algo: iql, datasets: [walker2d-random]}}\nseeds: [0]\n",
          "walker2d-random");
  refused(base + "seeds: []\n", "'seeds'");
  refused(base + "seeds: [0]\nbudget: {synthetic_share: 1.5}\n", "synthetic_share");
  refused(base + "seeds: [0]\ngoal: {treatment: hipode, control: real}\n", "two of the conditions");
  refused(base + "seeds: [0]\ngoal: {treatment: real, control: real}\n", "two of the conditions");
  refused(base + "seeds: [0]\ngoal: {treatment: real, contrl: real}\n", "goal.contrl");
  refused(base + "seeds: [0]\ngoal: [hipode]\n", "'goal' must be a mapping");
  refused(base + "seeds: [0, 1]\nmore_seeds: {seeds: [1, 2], cells: [{learner: td3bc, dataset: hopper-random}]}\n",
          "seed 1 is already one of 'seeds'");
  refused(base + "seeds: [0]\nmore_seeds: {seeds: [1], cells: [{learner: td3bc, dataset: walker2d-random}]}\n",
          "does not run on dataset 'walker2d-random'");
  refused(base + "seeds: [0]\nmore_seeds: {seeds: [1], cells: [{learner: iql, dataset: hopper-random}]}\n",
          "no learner 'iql'");
  refused(base + "seeds: [0]\nmore_seeds: {seeds: [1], cells: []}\n", "more_seeds.cells");
  refused(base + "seeds: [0]\nmore_seeds: {seeds: [1], cells: [{learner: td3bc}]}\n", "{learner: L, dataset: D}");
  refused(base + "seeds: [0]\nmore_seeds: {seed: [1]}\n", "more_seeds.seed");
  const std::string more = base + "seeds: [0]\nmore_seeds: {seeds: [1], cells: [{learner: td3bc, dataset: hopper-random}], ";
  refused(more + "conditions: [nov]}\n", "more_seeds.conditions: no condition 'nov'");
  refused(more + "conditions: [real, real]}\n", "'real' is listed twice");
  refused(more + "conditions: []}\n", "'more_seeds.conditions' must list");
  const std::string with = "name: x\ndatasets: [hopper-random]\nlearners: {td3bc: {algo: td3bc}}\nseeds: [0]\n"
                           "conditions: {real: {}, hipode: {augment: []}, ";
  refused(with + "b: {synthetic_from: nov}}\n", "synthetic_from 'nov' is not a condition with 'augment'");
  refused(with + "b: {synthetic_from: real}}\n", "synthetic_from 'real' is not a condition with 'augment'");
  refused(with + "b: {synthetic_from: hipode}, c: {synthetic_from: b}}\n", "synthetic_from 'b' is not a condition");
  refused(with + "b: {augment: [], synthetic_from: hipode}}\n", "one of the two");
  refused(with + "b: {synthetic_from: hipode, augment_steps: 5}}\n", "augment_steps needs 'augment'");
  refused(with + "b: {synthetic_share: 0.3}}\n", "need synthetic data");
  refused(with + "b: {synthetic_from: hipode, synthetic_share: 1}}\n", "conditions.b.synthetic_share must lie in");
  refused(with + "b: {augment: [], augment_steps: 0}}\n", "conditions.b.augment_steps must be positive");
  refused(with + "b: {augment: [], colour: red}}\n", "condition 'b': unknown key 'colour'");
  refused(base + "seeds: [0]\nholm_family: seeds\n", "holm_family: 'seeds' is not datasets");
  refused(base + "seeds: [0]\norder: learners\n", "order: 'learners' is not seeds");
}

TEST(ExperimentSummary, LastMeanOfTheLastFiveAndBest) {
  json evaluations = json::array();
  // Scores 10, 50, 20, 30, 40, 35, 25 at steps 1..7: last 25; last five 20, 30, 40, 35, 25 -> 30; best 50 at 2.
  const double scores[] = {10, 50, 20, 30, 40, 35, 25};
  for (int i = 0; i < 7; ++i) evaluations.push_back({{"step", i + 1}, {"score", scores[i]}});
  const json s = experiment::summarize_evaluations(evaluations);
  EXPECT_DOUBLE_EQ(s["last"].get<double>(), 25);
  EXPECT_DOUBLE_EQ(s["last_k_mean"].get<double>(), 30);
  EXPECT_EQ(s["k"].get<int>(), 5);
  EXPECT_DOUBLE_EQ(s["best"].get<double>(), 50);
  EXPECT_EQ(s["best_step"].get<int>(), 2);
  // Fewer than five: the mean of all.
  const json short_run = experiment::summarize_evaluations(json::array({{{"step", 1}, {"score", 4.0}}, {{"step", 2}, {"score", 8.0}}}));
  EXPECT_DOUBLE_EQ(short_run["last_k_mean"].get<double>(), 6);
  EXPECT_THROW(experiment::summarize_evaluations(json::array()), experiment::ExperimentError);
}

// Records written by hand: the report's paired gain and its table follow from them alone.
TEST(ExperimentReport, TablesAndPlotsFromHandMadeRecords) {
  const std::string dir = make_log_dir(test_name());
  const std::string text = std::string(kSmall) + "results_dir: " + dir + "/results\n";
  const auto e = experiment::load_experiment(write_description(dir, text));
  const auto jobs = experiment::plan(e, "/b");
  // hopper-random, td3bc: real scores by seed 3 -> 10, 7 -> 20; hipode 3 -> 14, 7 -> 21 (last-5 mean).
  // Paired gains 4 and 1: mean 2.5. walker2d: no records (left out, counted).
  auto learn_record = [&](const std::string& condition, int seed, double score) {
    write_learn_record(e, "hopper-random", condition, seed, score);
  };
  learn_record("real", 3, 10);
  learn_record("real", 7, 20);
  learn_record("hipode", 3, 14);
  learn_record("hipode", 7, 21);
  const fs::path report = write_test_report(e, jobs, dir);
  const std::string md = text_of(report);
  EXPECT_NE(md.find("4 of 12 learner runs have a record (8 still to run)"), std::string::npos) << md;
  EXPECT_NE(md.find("The runners' checkouts: `abc`; the programs were built from: not recorded for 4 records"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| real | 2 | 17.0 ± 7.1 | 15.0 ± 7.1 | 17.0 ± 7.1 |"), std::string::npos) << md;
  // Seed by seed, the pairs: 10 and 14 (+4), 20 and 21 (+1).
  EXPECT_NE(md.find("| condition | seed 3 | seed 7 |\n|---|---:|---:|\n| real | 10.0 | 20.0 |\n| hipode | 14.0 | 21.0 |\n"
                    "| hipode - real | +4.0 | +1.0 |\n"),
            std::string::npos) << md;
  // Gains 4 and 1: mean +2.5; bootstrap of two values lies in [1, 4]; t = 2.5 / (2.121 / sqrt 2) = 1.667, p = 0.344.
  // Holm over td3bc's two planned datasets, walker2d's test not made yet counting as p = 1: 2 x 0.344.
  EXPECT_NE(md.find("| td3bc | hipode - real | hopper-random | 2 | +2.5 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 0.344 | 0.688 |"), std::string::npos) << md;
  EXPECT_NE(md.find("[+1.0, +4.0]"), std::string::npos) << md;
  // The t interval: 2.5 -+ t(0.975, 1) 12.706 x 2.121 / sqrt 2 = [-16.6, +21.6].
  EXPECT_NE(md.find("| [+1.0, +4.0] | [-16.6, +21.6] | 0.344 |"), std::string::npos) << md;
  // t(0.975, 1) 12.706 / (z 1.960 x sqrt(1 / 2)) = 9.2.
  EXPECT_NE(md.find("at 2 pairs about 9.2 times as wide"), std::string::npos) << md;
  for (const char* png : {"curves-hopper-random-td3bc.png", "forest-td3bc.png"}) {
    const cv::Mat image = cv::imread((report.parent_path() / "plots" / png).string());
    EXPECT_FALSE(image.empty()) << png;
    EXPECT_NE(md.find(std::string("plots/") + png), std::string::npos) << png;
  }
  // The same records, the same report, byte for byte (seeded bootstraps).
  const std::string first = md;
  write_test_report(e, jobs, dir);
  EXPECT_EQ(text_of(report), first);
}

// hipode-value-check's records (deploy/experiments/value-check.sh) become a table of their own, by
// dataset and yardstick policy; a record of a dataset the experiment does not have is left out.
// hipode-critic-probe's records (critic-values.py --probe): one row per dataset and condition,
// means over seeds and paired differences to real only over the seeds both have.
// A sweep of many conditions draws its learning curves in groups, each beside real only and
// hipode; a chart an earlier report drew that the conditions no longer make is removed.
TEST(ExperimentReport, ASweepsCurvesComeInGroupsBesideRealAndHipode) {
  const std::string dir = make_log_dir(test_name());
  std::string text = "name: sweep\ndatasets: [hopper-random]\nlearners: {td3bc: {algo: td3bc}}\nseeds: [0, 1]\n"
                     "conditions: {real: {}, hipode: {augment: []}";
  for (int k = 1; k <= 7; ++k)
    text += ", lever" + std::to_string(k) + ": {augment: [--candidates, \"" + std::to_string(k + 1) + "\"]}";
  text += "}\nresults_dir: " + dir + "/results\n";
  const auto e = experiment::load_experiment(write_description(dir, text));
  const auto jobs = experiment::plan(e, "/b");
  for (const auto& c : e.conditions)
    for (int seed : {0, 1}) write_learn_record(e, "hopper-random", c.name, seed, 10.0 + seed);
  const fs::path plots = fs::path(dir) / "report" / "plots";
  fs::create_directories(plots);
  std::ofstream(plots / "curves-hopper-random-td3bc.png") << "an earlier report's one chart";
  std::ofstream(plots / "curves-hopper-random-td3bc-9.png") << "an earlier report's ninth group";
  std::ofstream(plots / "curves-hopper-random-td3bc-extra.png") << "not a chart of the report's";
  const std::string md = text_of(write_test_report(e, jobs, dir, 200));
  // Seven levers, three to a chart beside real and hipode: 3, 3 and 1.
  for (const std::string group : {"real, hipode, lever1, lever2, lever3", "real, hipode, lever4, lever5, lever6",
                                  "real, hipode, lever7"})
    EXPECT_NE(md.find("![hopper-random td3bc: " + group + "]"), std::string::npos) << group << "\n" << md;
  for (int k = 1; k <= 3; ++k) {
    const std::string png = "curves-hopper-random-td3bc-" + std::to_string(k) + ".png";
    EXPECT_FALSE(cv::imread((plots / png).string()).empty()) << png;
    EXPECT_NE(md.find("(plots/" + png + ")"), std::string::npos) << png;
  }
  EXPECT_FALSE(fs::exists(plots / "curves-hopper-random-td3bc.png")) << "the one chart of fewer conditions";
  EXPECT_FALSE(fs::exists(plots / "curves-hopper-random-td3bc-9.png"));
  EXPECT_TRUE(fs::exists(plots / "curves-hopper-random-td3bc-extra.png")) << "only the report's own charts go";
}

TEST(ExperimentReport, CriticProbeRecordsMakeATable) {
  const std::string dir = make_log_dir(test_name());
  const auto e = experiment::load_experiment(
      write_description(dir, std::string(kSmall) + "results_dir: " + dir + "/results\n"));
  const auto jobs = experiment::plan(e, "/b");
  EXPECT_EQ(text_of(write_test_report(e, jobs, dir, 200)).find("against the truth"), std::string::npos)
      << "no records, no section";
  auto record = [&](const std::string& condition, int seed, double q, double g, double error) {
    const json r{{"dataset", "hopper-random"}, {"learner", "td3bc"}, {"condition", condition}, {"seed", seed},
                 {"step", 300}, {"steps", 300}, {"files", {{{"q_data_action", q}, {"q_policy_action", q + 1}}}},
                 {"truth", {{"true_return", g}, {"smoothed_error", error}}}};
    experiment::write_json_atomically(
        e.results_dir / "critic-probe" / fmt::format("hopper-random-td3bc-{}-s{}.json", condition, seed), r);
  };
  record("real", 3, 100, 150, -20);
  record("real", 7, 110, 160, -30);
  record("hipode", 3, 104, 149, -14);
  record("hipode", 7, 112, 163, -27);
  record("hipode", 9, 200, 300, 0);  // no real only of seed 9: in the mean, not in the pairs
  const std::string md = text_of(write_test_report(e, jobs, dir, 200));
  EXPECT_NE(md.find("## TD3+BC's critic on the data and against the truth"), std::string::npos) << md;
  EXPECT_NE(md.find("| hopper-random | real | 2 | 105.0 | 155.0 | -25.0 |"), std::string::npos) << md;
  // Means over 3 seeds (138.7, 204.0, -13.7); pairs over 3 and 7: +3.0, +1.0, +4.5.
  EXPECT_NE(md.find("| hopper-random | hipode | 3 | 138.7 (+3.0) | 204.0 (+1.0) | -13.7 (+4.5) |"), std::string::npos)
      << md;
  // A record without the truth is refused, named.
  std::ofstream(e.results_dir / "critic-probe" / "broken.json") << R"({"files": []})";
  try {
    write_test_report(e, jobs, dir, 200);
    ADD_FAILURE() << "a broken record was read";
  } catch (const experiment::ExperimentError& ex) {
    EXPECT_NE(std::string(ex.what()).find("broken.json: not a hipode-critic-probe record"), std::string::npos)
        << ex.what();
  }
  // So is a probe of a run still training: its checkpoint, not its final critic.
  fs::remove(e.results_dir / "critic-probe" / "broken.json");
  std::ofstream(e.results_dir / "critic-probe" / "early.json")
      << R"({"step": 50, "steps": 300, "files": [{"q_data_action": 1}], "truth": {"true_return": 1, "smoothed_error": 0}})";
  try {
    write_test_report(e, jobs, dir, 200);
    ADD_FAILURE() << "a probe of an unfinished run was read";
  } catch (const experiment::ExperimentError& ex) {
    EXPECT_NE(std::string(ex.what()).find("early.json: a probe at step 50 of 300, not of a finished run"),
              std::string::npos)
        << ex.what();
  }
}

TEST(ExperimentReport, ValueCheckRecordsMakeATable) {
  const std::string dir = make_log_dir(test_name());
  const std::string text = std::string(kSmall) + "results_dir: " + dir + "/results\n";
  const auto e = experiment::load_experiment(write_description(dir, text));
  const auto jobs = experiment::plan(e, "/b");
  EXPECT_EQ(text_of(write_test_report(e, jobs, dir, 200)).find("value check"), std::string::npos)
      << "no records, no section";
  const fs::path records = e.results_dir / "value-check";
  fs::create_directories(records);
  auto record = [&](const std::string& name, const std::string& dataset) {
    const json r{{"run", "work/x/augment/" + dataset + "/hipode-a0"},
                 {"policy", "work/x/runs/" + dataset + "/td3bc/real/s0/policy.ckpt"},
                 {"states", 1000},
                 {"candidates", 10},
                 {"within_state",
                  {{"rank_correlation", {{"mean", 0.0821}, {"ci95", {0.049, 0.1151}}}},
                   {"argmax_is_best", 0.139},
                   {"argmax_is_best_by_chance", 0.1},
                   {"true_gain", {{"mean", 0.364}, {"ci95", {0.171, 0.558}}}},
                   {"best_gain", {{"mean", 1.734}, {"ci95", {1.6, 1.9}}}},
                   {"learned_gain", {{"mean", 4.4912}, {"ci95", {4.3, 4.7}}}}}},
                 {"noise_floor", {{"scale", 0.001}, {"spread", 0.2}, {"best_gain", {{"mean", 0.318}, {"ci95", {0.2, 0.4}}}}}},
                 {"real_next", {{"rank_correlation", 0.634}, {"true_mean", 168.9}}}};
    std::ofstream(records / name) << r.dump();
  };
  record("hopper-random-td3bc-real-s0.json", "hopper-random");
  record("halfcheetah-expert-td3bc-real-s0.json", "halfcheetah-expert");
  {
    json smoothed = json::parse(text_of(records / "hopper-random-td3bc-real-s0.json"));
    smoothed["smoothing"] = 8;
    std::ofstream(records / "hopper-random-td3bc-real-s0-smoothed8.json") << smoothed.dump();
  }
  const std::string md = text_of(write_test_report(e, jobs, dir, 200));
  EXPECT_NE(md.find("## Does argmax V pick better next states? (the value check)"), std::string::npos) << md;
  EXPECT_NE(md.find("| hopper-random | hipode-a0 | td3bc/real/s0 | 1000 | 10 | 0.082 [0.049, 0.115] | 0.139 (0.10) | "
                    "+0.36 [+0.17, +0.56] | 1.73 | 0.32 | 4.49 | 0.63 |\n"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| hopper-random | hipode-a0 | td3bc/real/s0, G over 8 rollouts | 1000 | 10 |"), std::string::npos)
      << md;
  EXPECT_EQ(md.find("halfcheetah-expert"), std::string::npos) << md;
}

// More seeds of one cell: the answer above stays that of the first seeds (tables, comparisons,
// goal), and the second look counts every seed, in a section of its own.
TEST(ExperimentReport, MoreSeedsAreASecondLookBesideTheAnswer) {
  const std::string dir = make_log_dir(test_name());
  const std::string text = std::string(kSmall) + "results_dir: " + dir + "/results\n" +
                           "more_seeds: {seeds: [9], cells: [{learner: td3bc, dataset: hopper-random}]}\n";
  const auto e = experiment::load_experiment(write_description(dir, text));
  const auto jobs = experiment::plan(e, "/b");
  auto learn_record = [&](const std::string& condition, int seed, double score) {
    write_learn_record(e, "hopper-random", condition, seed, score);
  };
  // Seeds 3 and 7 as in TablesAndPlotsFromHandMadeRecords (gains 4 and 1), seed 9 adds a gain of 3.
  learn_record("real", 3, 10);
  learn_record("real", 7, 20);
  learn_record("hipode", 3, 14);
  learn_record("hipode", 7, 21);
  learn_record("real", 9, 30);
  learn_record("hipode", 9, 33);
  const std::string md = text_of(write_test_report(e, jobs, dir));
  const auto second_look = md.find("## More seeds: a second look");
  ASSERT_NE(second_look, std::string::npos) << md;
  const std::string answer = md.substr(0, second_look);
  const std::string more = md.substr(second_look, md.find("## The synthetic data") - second_look);
  EXPECT_NE(md.find("4 of 12 learner runs have a record (8 still to run), and 2 of the 2 runs of more seeds"),
            std::string::npos) << md;
  EXPECT_NE(answer.find("| real | 2 | 17.0 ± 7.1 | 15.0 ± 7.1 | 17.0 ± 7.1 |"), std::string::npos) << answer;
  EXPECT_NE(answer.find("| td3bc | hipode - real | hopper-random | 2 | +2.5 |"), std::string::npos) << answer;
  EXPECT_NE(answer.find("| 0.344 | 0.688 |"), std::string::npos) << answer;
  EXPECT_NE(more.find("Seeds 9 ("), std::string::npos) << more;
  EXPECT_NE(more.find("### hopper-random, td3bc, 3 seeds"), std::string::npos) << more;
  // Last = score + 2: 12, 22, 32; last-5 (both evaluations) = score: 10, 20, 30.
  EXPECT_NE(more.find("| real | 3 | 22.0 ± 10.0 | 20.0 ± 10.0 | 22.0 ± 10.0 |"), std::string::npos) << more;
  EXPECT_NE(more.find("| real | 10.0 | 20.0 | 30.0 |\n| hipode | 14.0 | 21.0 | 33.0 |\n| hipode - real | +4.0 | +1.0 | +3.0 |"),
            std::string::npos) << more;
  EXPECT_EQ(answer.find("seed 9"), std::string::npos) << answer;
  // Gains 4, 1, 3: mean 2.667, sd 1.528, t = 2.667 / (1.528 / sqrt 3) = 3.024 on 2 degrees of
  // freedom: p = 1 - t / sqrt(2 + t^2) = 0.094.
  EXPECT_NE(more.find("| td3bc | hipode - real | hopper-random | 3 | +2.7 |"), std::string::npos) << more;
  EXPECT_NE(more.find("| 0.094 | 0.094 |"), std::string::npos) << more;
  EXPECT_EQ(more.find("walker2d-medium-replay | "), std::string::npos) << "only the cells of more_seeds";
  EXPECT_EQ(more.find("synthetic files of their own"), std::string::npos) << more;
  // With files of their own, the section says which.
  const std::string with_files = std::string(kSmall) + "results_dir: " + dir + "/results\n" +
                                 "more_seeds: {seeds: [9], augment_seeds: [2], cells: [{learner: td3bc, dataset: "
                                 "hopper-random}]}\n";
  const auto e2 = experiment::load_experiment(write_description(dir, with_files));
  const std::string md2 = text_of(write_test_report(e2, experiment::plan(e2, "/b"), dir));
  EXPECT_NE(md2.find("The added seeds learn from synthetic files of their own (augmenter seed 2, "), std::string::npos)
      << md2;
}

// More seeds of some conditions alone: the second look shows and compares those; the answer keeps
// every condition.
TEST(ExperimentReport, MoreSeedsOfSomeConditionsCompareThemAlone) {
  const std::string dir = make_log_dir(test_name());
  std::string text = std::string(kSmall) + "results_dir: " + dir + "/results\n" +
                     "more_seeds: {seeds: [9], conditions: [real, hipode], cells: [{learner: td3bc, dataset: "
                     "hopper-random}]}\n";
  text.replace(text.find("learners:\n"), 10, "  nov: {augment: [--selection, random]}\nlearners:\n");
  const auto e = experiment::load_experiment(write_description(dir, text));
  for (const auto& [condition, seed, score] : std::vector<std::tuple<std::string, int, double>>{
           {"real", 3, 10}, {"real", 7, 20}, {"hipode", 3, 14}, {"hipode", 7, 21}, {"nov", 3, 12}, {"nov", 7, 22},
           {"real", 9, 30}, {"hipode", 9, 33}})
    write_learn_record(e, "hopper-random", condition, seed, score);
  const std::string md = text_of(write_test_report(e, experiment::plan(e, "/b"), dir));
  const auto second_look = md.find("## More seeds: a second look");
  ASSERT_NE(second_look, std::string::npos) << md;
  const std::string answer = md.substr(0, second_look);
  const std::string more = md.substr(second_look, md.find("## The synthetic data") - second_look);
  EXPECT_NE(answer.find("| td3bc | hipode - nov | hopper-random | 2 |"), std::string::npos) << answer;
  EXPECT_NE(answer.find("| nov | 2 |"), std::string::npos) << answer;
  EXPECT_NE(more.find("They run `real`, `hipode` alone (`more_seeds.conditions`)"), std::string::npos) << more;
  EXPECT_NE(more.find("| td3bc | hipode - real | hopper-random | 3 | +2.7 |"), std::string::npos) << more;
  EXPECT_EQ(more.find("nov"), std::string::npos) << "no row, no contrast of a condition they do not run: " << more;
  EXPECT_NE(more.find("| hipode - real | +4.0 | +1.0 | +3.0 |"), std::string::npos) << more;
}

// A condition added after the others (a baseline) is left out of the aggregates until it has runs
// on as many datasets, so that every row pools the same datasets.
TEST(ExperimentReport, AggregatesLeaveOutAConditionBehindTheOthers) {
  const std::string dir = make_log_dir(test_name());
  std::string text = std::string(kSmall) + "results_dir: " + dir + "/results\n";
  text.replace(text.find("learners:\n"), 10, "  nov: {augment: [--selection, random]}\nlearners:\n");
  const auto e = experiment::load_experiment(write_description(dir, text));
  for (const std::string dataset : {"hopper-random", "walker2d-medium-replay"})
    for (const auto& [condition, seed, score] : std::vector<std::tuple<std::string, int, double>>{
             {"real", 3, 10}, {"real", 7, 20}, {"hipode", 3, 14}, {"hipode", 7, 21}})
      write_learn_record(e, dataset, condition, seed, score);
  write_learn_record(e, "hopper-random", "nov", 3, 12);
  const std::string md = text_of(write_test_report(e, experiment::plan(e, "/b"), dir));
  const auto aggregates = md.substr(md.find("## Aggregates"));
  EXPECT_NE(aggregates.find("| td3bc | real | 2 | 4 |"), std::string::npos) << aggregates;
  EXPECT_NE(aggregates.find("| td3bc | hipode | 2 | 4 |"), std::string::npos) << aggregates;
  EXPECT_EQ(aggregates.find("| td3bc | nov |"), std::string::npos) << aggregates;
  EXPECT_NE(aggregates.find("Left out, with runs on fewer datasets than the others so far: td3bc: nov."),
            std::string::npos)
      << aggregates;
  // Once it has caught up, it is back, over the same datasets.
  write_learn_record(e, "walker2d-medium-replay", "nov", 3, 12);
  const std::string caught_up = text_of(write_test_report(e, experiment::plan(e, "/b"), dir));
  EXPECT_NE(caught_up.find("| td3bc | nov | 2 | 2 |"), std::string::npos) << caught_up;
  EXPECT_EQ(caught_up.find("Left out"), std::string::npos) << caught_up;
}

// The rule for more seeds, checked against the description's more_seeds: a cell whose seeds are all
// in gets more if either interval of the goal's contrast contains 0; the report names a cell the
// rule picks and the description lacks, and one the description has and the rule does not pick.
TEST(ExperimentReport, TheRuleForMoreSeedsIsCheckedAgainstTheDescription) {
  const std::string dir = make_log_dir(test_name());
  const std::string text = std::string(kSmall) + "results_dir: " + dir + "/results\n" +
                           "goal: {treatment: hipode, control: real, mean_gain: 3, ci_above_zero: 0.5}\n"
                           "more_seeds: {seeds: [9], cells: [{learner: td3bc, dataset: walker2d-medium-replay}]}\n";
  const auto e = experiment::load_experiment(write_description(dir, text));
  // hopper-random: gains 4 and 1, a bootstrap CI of [1, 4] but a t interval on 1 degree of freedom
  // of 2.5 +- 12.7 x 1.5: picked. walker2d-medium-replay: gains 10 and 10.1, both intervals near 10.
  write_learn_record(e, "hopper-random", "real", 3, 10);
  write_learn_record(e, "hopper-random", "real", 7, 20);
  write_learn_record(e, "hopper-random", "hipode", 3, 14);
  write_learn_record(e, "hopper-random", "hipode", 7, 21);
  write_learn_record(e, "walker2d-medium-replay", "real", 3, 10);
  write_learn_record(e, "walker2d-medium-replay", "real", 7, 20);
  write_learn_record(e, "walker2d-medium-replay", "hipode", 3, 20);
  write_learn_record(e, "walker2d-medium-replay", "hipode", 7, 30.1);
  const std::string md = text_of(write_test_report(e, experiment::plan(e, "/b"), dir));
  EXPECT_NE(md.find("The rule for more seeds: a cell gets them once its 2 seeds are in, if the bootstrap CI or the "
                    "t interval of hipode - real contains 0. It picks: td3bc on hopper-random. Still to answer: iql "
                    "on walker2d-medium-replay. **Picked but not in `more_seeds`: td3bc on hopper-random** (add "
                    "them). **In `more_seeds` but not picked: td3bc on walker2d-medium-replay.**"),
            std::string::npos)
      << md;
  // Once the description follows the rule, the report says only what the rule picks.
  const std::string followed = std::string(kSmall) + "results_dir: " + dir + "/results\n" +
                               "goal: {treatment: hipode, control: real, mean_gain: 3, ci_above_zero: 0.5}\n"
                               "more_seeds: {seeds: [9], cells: [{learner: td3bc, dataset: hopper-random}]}\n";
  const auto e2 = experiment::load_experiment(write_description(dir, followed));
  const std::string md2 = text_of(write_test_report(e2, experiment::plan(e2, "/b"), dir));
  EXPECT_NE(md2.find("It picks: td3bc on hopper-random. Still to answer: iql on walker2d-medium-replay.\n"),
            std::string::npos)
      << md2;
  EXPECT_EQ(md2.find("more_seeds`: "), std::string::npos) << md2;
}

// holm_family: contrasts makes each learner one family over all its contrasts and datasets (a sweep
// of levers on one dataset); the default corrects each contrast over its datasets alone.
TEST(ExperimentReport, HolmsFamilyCanBeEveryContrastOfALearner) {
  const std::string dir = make_log_dir(test_name());
  // kSmall with a third condition: hipode - real, nov - real and hipode - nov on 2 datasets.
  std::string text = std::string(kSmall) + "results_dir: " + dir + "/results\n";
  text.insert(text.find("learners:"), "  nov: {augment: [--selection, random]}\n");
  auto report_of = [&](const std::string& description) {
    const auto e = experiment::load_experiment(write_description(dir, description));
    write_learn_record(e, "hopper-random", "real", 3, 10);
    write_learn_record(e, "hopper-random", "real", 7, 20);
    write_learn_record(e, "hopper-random", "hipode", 3, 14);  // gains 4, 1: p 0.344
    write_learn_record(e, "hopper-random", "hipode", 7, 21);
    write_learn_record(e, "hopper-random", "nov", 3, 12);     // gains 2, 3: t 5 on 1 df, p 0.126
    write_learn_record(e, "hopper-random", "nov", 7, 23);
    return text_of(write_test_report(e, experiment::plan(e, "/b"), dir));
  };
  // Each contrast over its 2 planned datasets: Holm p = 2 p.
  const std::string md = report_of(text);
  EXPECT_NE(md.find("| td3bc | hipode - real | hopper-random | 2 | +2.5 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 0.344 | 0.688 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 0.126 | 0.251 |"), std::string::npos) << md;
  EXPECT_NE(md.find("over the planned datasets of one learner and contrast"), std::string::npos) << md;
  // One family of 3 contrasts x 2 datasets: 0.126 x 6 = 0.754, and 0.344 x 5 above 1.
  const std::string md2 = report_of(text + "holm_family: contrasts\n");
  EXPECT_NE(md2.find("| 0.126 | 0.754 |"), std::string::npos) << md2;
  EXPECT_NE(md2.find("| 0.344 | 1.000 |"), std::string::npos) << md2;
  EXPECT_NE(md2.find("every contrast on every planned dataset of one learner (`holm_family: contrasts`)"),
            std::string::npos)
      << md2;
}

// Holm corrects over every dataset the learner is planned on: one whose seeds are all in is not
// called a gain while the others could still make it an unremarkable member of the family.
TEST(ExperimentReport, HolmCountsTheDatasetsNotYetRunAsPValuesOfOne) {
  const std::string dir = make_log_dir(test_name());
  const auto e = experiment::load_experiment(write_description(dir, R"(name: family
datasets: [hopper-random, walker2d-random, halfcheetah-random]
conditions: {real: {}, hipode: {augment: []}}
learners: {td3bc: {algo: td3bc}}
seeds: [3, 7, 11]
)" + std::string("results_dir: ") + dir + "/results\n"));
  const auto jobs = experiment::plan(e, "/b");
  // hopper-random: gains 2, 3, 4: mean 3, sd 1, t = 3 / (1 / sqrt 3) = 5.196 on 2 degrees of freedom,
  // p = 1 - t / sqrt(2 + t^2) = 0.0351: below 0.05 alone, 3 x 0.0351 = 0.105 in a family of three.
  for (const auto& [seed, real, hipode] : {std::tuple{3, 10.0, 12.0}, {7, 20.0, 23.0}, {11, 30.0, 34.0}}) {
    write_learn_record(e, "hopper-random", "real", seed, real);
    write_learn_record(e, "hopper-random", "hipode", seed, hipode);
  }
  std::string md = text_of(write_test_report(e, jobs, dir));
  EXPECT_NE(md.find("| td3bc | hipode - real | hopper-random | 3 | +3.0 | [+2.0, +4.0] |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 0.035 | 0.105 |  |"), std::string::npos) << md;
  EXPECT_EQ(md.find("| **gain** |"), std::string::npos) << md;
  // walker2d-random: gains 1, 1.5, 2; halfcheetah-random: gains 4, 6, 8; both t = 5.196 again, p 0.0351.
  // Holm over three equal p-values: 3 p for the smallest, 2 p and p for the next, each raised to the
  // maximum so far: 0.105 for all three, as the bound said.
  for (const auto& [seed, real, hipode, cheetah_real, cheetah_hipode] :
       {std::tuple{3, 1.0, 2.0, 0.0, 4.0}, {7, 2.0, 3.5, 0.0, 6.0}, {11, 3.0, 5.0, 0.0, 8.0}}) {
    write_learn_record(e, "walker2d-random", "real", seed, real);
    write_learn_record(e, "walker2d-random", "hipode", seed, hipode);
    write_learn_record(e, "halfcheetah-random", "real", seed, cheetah_real);
    write_learn_record(e, "halfcheetah-random", "hipode", seed, cheetah_hipode);
  }
  md = text_of(write_test_report(e, jobs, dir));
  EXPECT_NE(md.find("| td3bc | hipode - real | walker2d-random | 3 | +1.5 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| td3bc | hipode - real | halfcheetah-random | 3 | +6.0 |"), std::string::npos) << md;
  std::size_t rows = 0;
  for (auto at = md.find("| 0.035 | 0.105 |  |"); at != std::string::npos; at = md.find("| 0.035 | 0.105 |  |", at + 1))
    ++rows;
  EXPECT_EQ(rows, 3u) << md;
  EXPECT_EQ(md.find("| **gain** |"), std::string::npos) << md;
}

// The goal of the description, checked from hand-made records: each criterion's figure follows
// from them alone, and nothing is decided before every planned pair is in.
TEST(ExperimentReport, TheGoalIsCheckedOnceEveryPairIsIn) {
  const std::string dir = make_log_dir(test_name());
  const auto e = experiment::load_experiment(write_description(dir, R"(name: goal
datasets: [hopper-random, walker2d-random]
conditions: {real: {}, hipode: {augment: []}, nov: {augment: [--selection, random]}}
learners: {td3bc: {algo: td3bc}}
seeds: [3, 7]
goal: {treatment: hipode, control: real, mean_gain: 1, ci_above_zero: 0.5, no_significant_loss: true, above: [nov]}
)" + std::string("results_dir: ") + dir + "/results\n"));
  const auto jobs = experiment::plan(e, "/b");
  const auto learn_record = [&](const std::string& dataset, const std::string& condition, int seed, double score) {
    write_learn_record(e, dataset, condition, seed, score);
  };
  // hopper-random: hipode - real = 4, 2 (CI [2, 4], above 0); hipode - nov = -1, -1.
  // walker2d-random: hipode - real = -1, -1 (equal non-zero differences: p = 0, a significant
  // loss after Holm too); hipode - nov = +1, +1. Pooled: hipode - real (4 + 2 - 1 - 1) / 4 = +1.0
  // (the goal's 1: met); hipode - nov 0 (not above 0).
  learn_record("hopper-random", "real", 3, 10);
  learn_record("hopper-random", "real", 7, 20);
  learn_record("hopper-random", "hipode", 3, 14);
  learn_record("hopper-random", "hipode", 7, 22);
  learn_record("hopper-random", "nov", 3, 15);
  learn_record("hopper-random", "nov", 7, 23);
  learn_record("walker2d-random", "real", 3, 30);
  learn_record("walker2d-random", "real", 7, 40);
  learn_record("walker2d-random", "hipode", 3, 29);
  learn_record("walker2d-random", "hipode", 7, 39);
  learn_record("walker2d-random", "nov", 3, 28);
  std::string md = text_of(write_test_report(e, jobs, dir));
  EXPECT_NE(md.find("**td3bc: not decided yet** (7 of the 8 planned pairs in)."), std::string::npos) << md;
  EXPECT_NE(md.find("| td3bc | hipode - real, pooled over datasets | at least +1.0 | +1.0 ["), std::string::npos) << md;
  EXPECT_NE(md.find("| (interim) |"), std::string::npos) << md;
  EXPECT_EQ(md.find("| **no** |"), std::string::npos) << md;

  learn_record("walker2d-random", "nov", 7, 38);
  md = text_of(write_test_report(e, jobs, dir));
  EXPECT_NE(md.find("| td3bc | hipode - real, pooled over datasets | at least +1.0 | +1.0 ["), std::string::npos) << md;
  EXPECT_NE(md.find("| td3bc | datasets where the CI of hipode - real lies above 0 | at least 1 of 2 | 1 of 2 (t interval: 0) | yes |"),
            std::string::npos) << md;
  EXPECT_NE(md.find("| td3bc | datasets with a significant loss (Holm p < 0.05) | none | walker2d-random | **no** |"),
            std::string::npos) << md;
  EXPECT_NE(md.find("| td3bc | hipode - nov, pooled over datasets | above 0 | +0.0 ["), std::string::npos) << md;
  EXPECT_NE(md.find("**td3bc: the goal is not met** (2 of 4 criteria met)."), std::string::npos) << md;
  EXPECT_EQ(md.find("(interim)"), std::string::npos) << md;
}

// The ETA follows the closest evidence: the runs recorded on this CPU with the runner's build (their
// median), else the learners running now, else the newest record (an older record of a slower
// machine does not count beside it).
TEST(ExperimentStatus, TheEtaFollowsThisMachinesRecordsThenTheLearnersRunningNowThenTheNewestRecord) {
  const std::string dir = make_log_dir(test_name());
  const auto e = experiment::load_experiment(write_description(dir, R"(name: eta
datasets: [hopper-random]
conditions: {real: {}}
learners: {td3bc: {algo: td3bc}}
seeds: [0, 1, 2, 3]
budget: {learn_steps: 1000, eval_every: 500}
)" + std::string("results_dir: ") + dir + "/results\nwork_dir: " + dir + "/work\ndata_dir: " + dir + "/data\n"));
  const auto jobs = experiment::plan(e, "/b");
  const auto job = [&](const std::string& id) -> const experiment::Job& { return job_of(jobs, id); };
  const auto& dataset = job("dataset/hopper-random");
  experiment::write_json_atomically(dataset.record, json{{"kind", "dataset"}, {"wall_seconds", 5.0}});
  fs::create_directories(dataset.data_file.parent_path());
  std::ofstream(dataset.data_file) << "the dataset";
  const json here = experiment::machine_description();
  const auto record_of = [](const std::string& finished, double train_seconds, const json& machine = json::object()) {
    return json{{"kind", "learn"}, {"finished", finished}, {"train_seconds", train_seconds}, {"eval_seconds", 10.0},
                {"machine", machine}, {"summary", {{"last", 1.0}, {"last_k_mean", 1.0}, {"best", 1.0}}}};
  };
  // s1 on a slow machine long ago, s0 on another lately: 1010 s and 110 s, train plus evaluation.
  experiment::write_json_atomically(job("learn/hopper-random/td3bc/real/s1").record, record_of("2026-01-01T00:00:00Z", 1000));
  experiment::write_json_atomically(job("learn/hopper-random/td3bc/real/s0").record, record_of("2026-02-01T00:00:00Z", 100));
  const auto& s3 = job("learn/hopper-random/td3bc/real/s3");
  experiment::Status s = experiment::experiment_status(e, jobs);
  EXPECT_EQ(s.left, 2u);
  EXPECT_FALSE(s.eta_guessed);
  EXPECT_DOUBLE_EQ(s.eta_seconds, 2 * 110.0) << "s2 and s3 at the newest record's time (the mean of both is 560)";
  EXPECT_EQ(s.eta_jobs, 1) << "no runner runs: one job at a time";
  ASSERT_EQ(s.blocks.size(), 1u);
  EXPECT_EQ(s.blocks[0].name, "hopper-random");
  EXPECT_EQ(s.blocks[0].total, 5u) << "the dataset and four learner runs";
  EXPECT_EQ(s.blocks[0].done, 3u) << "the dataset, s0 and s1";
  EXPECT_DOUBLE_EQ(s.blocks[0].eta_seconds, s.eta_seconds) << "the one block is whole when the experiment is";

  // s2 running (a runner of 2 jobs: this process stands in for it), half done at 50 steps/s now.
  const auto& s2 = job("learn/hopper-random/td3bc/real/s2");
  fs::create_directories(s2.run_dir);
  std::ofstream(s2.run_dir / "evaluations.csv") << "step,score\n500,10.0\n";
  std::ofstream(s2.run_dir / "learn.err") << "[info] step 400/1000 (80 steps/s), ...\n"
                                          << "[info] step 500: return 1.0\n[info] step 520/1000 (50 steps/s), ...\n";
  experiment::write_json_atomically(e.work_dir / "runner.json",
      json{{"pid", static_cast<int>(getpid())}, {"started", "2026-03-01T00:00:00Z"}, {"jobs", 2},
           {"running", json::array({{{"id", s2.id}}})}});
  s = experiment::experiment_status(e, jobs);
  EXPECT_EQ(s.running, 1u);
  // The kind's rate now is 50 steps/s: s2 has half of (1000 steps / 50 steps/s + 10 s of
  // evaluation) left, s3 all of it; 2 at a time.
  EXPECT_DOUBLE_EQ(s.eta_seconds, (0.5 * (1000.0 / 50 + 10) + (1000.0 / 50 + 10)) / 2);
  EXPECT_EQ(s.eta_jobs, 2);

  // Once a run of the kind is recorded on this CPU with this build (s3), its whole-run time counts
  // before the last minute's rate.
  experiment::write_json_atomically(s3.record, record_of("2026-04-01T00:00:00Z", 200, here));
  s = experiment::experiment_status(e, jobs);
  EXPECT_DOUBLE_EQ(s.eta_seconds, 0.5 * 210 / 2);

  // Of several such runs, the median: one slowed by other work beside it (s1, 1010 s) does not
  // stretch the estimate (the mean of 110, 1010 and 210 would be 443).
  experiment::write_json_atomically(job("learn/hopper-random/td3bc/real/s0").record, record_of("2026-04-02T00:00:00Z", 100, here));
  experiment::write_json_atomically(job("learn/hopper-random/td3bc/real/s1").record, record_of("2026-04-03T00:00:00Z", 1000, here));
  s = experiment::experiment_status(e, jobs);
  EXPECT_DOUBLE_EQ(s.eta_seconds, 0.5 * 210 / 2);

  // The runner's build is what runs the jobs: runs of another instruction set on this CPU do not
  // time them (the live rate does).
  json other_build = here;
  other_build["build_isa"] = "x86-64-v2";
  experiment::write_json_atomically(e.work_dir / "runner.json",
      json{{"pid", static_cast<int>(getpid())}, {"started", "2026-03-01T00:00:00Z"}, {"jobs", 2},
           {"machine", other_build}, {"running", json::array({{{"id", s2.id}}})}});
  fs::remove(s3.record);
  s = experiment::experiment_status(e, jobs);
  EXPECT_DOUBLE_EQ(s.eta_seconds, (0.5 * (1000.0 / 50 + 10) + (1000.0 / 50 + 10)) / 2);
}

// On a new machine the records are in but the files are not: a dataset or synthetic file that a
// run still to do reads is made again, so until then its job is not done, and it counts in the ETA.
// A file no run needs any more stays done without its file.
TEST(ExperimentStatus, AFileStillNeededIsNotDoneUntilItIsMadeAgain) {
  const std::string dir = make_log_dir(test_name());
  const auto e = experiment::load_experiment(write_description(dir, R"(name: remake
datasets: [hopper-random, walker2d-random]
conditions: {real: {}}
learners: {td3bc: {algo: td3bc}}
seeds: [0]
budget: {learn_steps: 1000, eval_every: 500}
)" + std::string("results_dir: ") + dir + "/results\nwork_dir: " + dir + "/work\ndata_dir: " + dir + "/data\n"));
  const auto jobs = experiment::plan(e, "/b");
  const auto job = [&](const std::string& id) -> const experiment::Job& { return job_of(jobs, id); };
  const auto line_of = [](const experiment::Status& s, const std::string& id) {
    for (const auto& l : s.lines)
      if (l.id == id) return l;
    throw std::runtime_error("no line " + id);
  };
  const json learn_record{{"kind", "learn"}, {"finished", "2026-01-01T00:00:00Z"}, {"train_seconds", 100.0},
                          {"eval_seconds", 10.0}, {"summary", {{"last", 1.0}, {"last_k_mean", 1.0}, {"best", 1.0}}}};
  // hopper-random's run is in: its dataset, whose file is gone, is needed by nothing.
  experiment::write_json_atomically(job("dataset/hopper-random").record, json{{"kind", "dataset"}, {"wall_seconds", 40.0}});
  experiment::write_json_atomically(job("learn/hopper-random/td3bc/real/s0").record, learn_record);
  // walker2d-random's dataset is recorded, its run is not.
  const auto& walker = job("dataset/walker2d-random");
  experiment::write_json_atomically(walker.record, json{{"kind", "dataset"}, {"wall_seconds", 40.0}});
  experiment::Status s = experiment::experiment_status(e, jobs);
  EXPECT_EQ(s.done, 2u) << "hopper-random's dataset and run";
  EXPECT_EQ(s.left, 2u) << "walker2d-random's dataset, to make again, and its run";
  EXPECT_EQ(line_of(s, walker.id).state, "left");
  EXPECT_NE(line_of(s, walker.id).detail.find("made again"), std::string::npos) << line_of(s, walker.id).detail;
  EXPECT_EQ(line_of(s, "dataset/hopper-random").state, "done");
  EXPECT_DOUBLE_EQ(s.eta_seconds, 40 + 110) << "the dataset at its records' time, the run at its record's";
  ASSERT_EQ(s.blocks.size(), 2u);
  EXPECT_EQ(s.blocks[0].done, s.blocks[0].total) << "hopper-random's block is answered";
  EXPECT_EQ(s.blocks[1].done, 1u) << "walker2d-random's block answers by its records: the dataset's is in";

  // The runner remaking it: running, not done.
  experiment::write_json_atomically(e.work_dir / "runner.json",
      json{{"pid", static_cast<int>(getpid())}, {"started", "2026-03-01T00:00:00Z"}, {"jobs", 1},
           {"running", json::array({{{"id", walker.id}, {"started", "2026-03-01T00:00:01Z"}}})}});
  s = experiment::experiment_status(e, jobs);
  EXPECT_EQ(s.running, 1u);
  EXPECT_EQ(line_of(s, walker.id).state, "running");
  EXPECT_NE(line_of(s, walker.id).detail.find("made again"), std::string::npos) << line_of(s, walker.id).detail;

  // Made again (the runner checks it against its record): done.
  fs::create_directories(walker.data_file.parent_path());
  std::ofstream(walker.data_file) << "the dataset";
  fs::remove(e.work_dir / "runner.json");
  s = experiment::experiment_status(e, jobs);
  EXPECT_EQ(s.done, 3u);
  EXPECT_EQ(s.left, 1u);
}

// A job's compute in its record is CPU time: a child that waits uses next to none, whatever its
// wall time, and the work of the processes it waited for counts (hipode-make-datasets runs
// hipode-collect).
TEST(ExperimentRun, AJobsComputeIsTheCpuTimeOfItsProcesses) {
  const std::string dir = make_log_dir(test_name());
  runtime::ChildProcess idle("/bin/sleep", {"1"}, dir + "/idle.out", dir + "/idle.err", "idle");
  EXPECT_FALSE(idle.cpu_seconds()) << "nothing to say while it runs";
  ASSERT_EQ(idle.wait(30s).value_or(-1), 0);
  ASSERT_TRUE(idle.cpu_seconds());
  EXPECT_LT(*idle.cpu_seconds(), 0.2) << "a second of sleep";
  runtime::ChildProcess busy("/bin/sh", {"-c", "/bin/sh -c 'i=0; while [ $i -lt 300000 ]; do i=$((i+1)); done'"},
                             dir + "/busy.out", dir + "/busy.err", "busy");
  ASSERT_EQ(busy.wait(120s).value_or(-1), 0);
  ASSERT_TRUE(busy.cpu_seconds());
  EXPECT_GT(*busy.cpu_seconds(), 0.05) << "the grandchild's loop";
}

// A tiny experiment on the hopper-random recipe at 1/200 size (5 000 rows): real only and HIPODE,
// a HIPODE augmenter of 200 steps, TD3+BC 300 steps; its folders under dir.
std::string tiny_description(const std::string& dir, const std::string& name, const std::string& seeds,
                             double synthetic_amount) {
  return write_description(
      dir, "name: " + name + "\n" +
               "datasets: [hopper-random]\n"
               "dataset_scale: 0.005\n"
               "conditions: {real: {}, hipode: {augment: []}}\n"
               "learners: {td3bc: {algo: td3bc}}\n"
               "seeds: " + seeds + "\n" +
               "budget: {learn_steps: 300, eval_every: 100, eval_episodes: 1, augment_steps: 200,\n"
               "         synthetic_amount: " + fmt::format("{}", synthetic_amount) + "}\n" +
               "data_dir: " + dir + "/data\nwork_dir: " + dir + "/work\nresults_dir: " + dir + "/results\n");
}

// A synthetic file with fewer transitions than its learners take (synthetic_amount per real one,
// the most of any condition that reads it) fails its own job, naming both numbers, and no learner of it starts. (A file cut short once
// failed its five learners one by one.)
TEST(ExperimentRun, ASyntheticFileTooSmallForItsLearnersFailsItsOwnJob) {
  const std::string dir = make_log_dir(test_name());
  // One and a half synthetic transitions per real one: generation keeps at most one per state.
  const std::string description = tiny_description(dir, "short", "[0]", 1.5);
  const auto e = experiment::load_experiment(description);
  const auto jobs = experiment::plan(e, HIPODE_BIN_DIR);
  ASSERT_EQ(jobs.size(), 4u);
  Process runner(kExperiment, {"run", description, "--nice", "0", "--only", "learn/hopper-random/td3bc/hipode"}, dir,
                 "run");
  EXPECT_EQ(runner.wait(180s).value_or(-1), 1) << runner.stderr_text();
  const std::string err = runner.stderr_text();
  EXPECT_NE(err.find("job augment/hopper-random/hipode/a0 failed: " + jobs[1].data_file.string() + " holds "),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("synthetic transitions and its learners take 7500 (synthetic_amount 1.5 of 5000 real ones)"),
            std::string::npos)
      << err;
  EXPECT_FALSE(fs::exists(jobs[1].record)) << "no record for a file its learners cannot use";
  EXPECT_EQ(err.find("start learn/"), std::string::npos) << "a learner of it started";
}

// The whole thing on tiny budgets (tiny_description), two seeds.
TEST(ExperimentRun, RunsStopsResumesNeverRedoesAndReports) {
  const std::string dir = make_log_dir(test_name());
  const std::string description = tiny_description(dir, "tiny", "[0, 1]", 0.5);
  const auto e = experiment::load_experiment(description);
  const auto jobs = experiment::plan(e, HIPODE_BIN_DIR);
  ASSERT_EQ(jobs.size(), 6u);
  {
    // Stopped once the first learner run has its record.
    Process runner(kExperiment, {"run", description, "--jobs", "2", "--nice", "0"}, dir, "run-1");
    const fs::path first = jobs[2].record;
    const auto deadline = std::chrono::steady_clock::now() + 120s * hipode::testing::time_scale();
    while (!fs::exists(first) && runner.running() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(20ms);
    ASSERT_TRUE(fs::exists(first)) << runner.stderr_text();
    Process status(kExperiment, {"status", description}, dir, "status-running");
    EXPECT_EQ(status.wait(30s).value_or(-1), 0);
    EXPECT_NE(status.stdout_text().find("runner pid"), std::string::npos) << status.stdout_text();
    runner.kill(SIGTERM);
    EXPECT_EQ(runner.wait(60s).value_or(-1), 3) << "stopped before the end: exit 3, so a chain with && ends there";
  }
  std::map<fs::path, fs::file_time_type> written;
  for (const auto& j : jobs)
    if (fs::exists(j.record)) written[j.record] = fs::last_write_time(j.record);
  ASSERT_GE(written.size(), 2u);  // the dataset and at least one learner run
  Process again(kExperiment, {"run", description, "--jobs", "2", "--nice", "0"}, dir, "run-2");
  ASSERT_EQ(again.wait(180s).value_or(-1), 0) << again.stderr_text();
  // The jobs stopped mid-way kept their first logs beside the resumed ones.
  int kept = 0;
  for (const auto& j : jobs)
    for (const auto& c : j.commands)
      if (fs::exists(c.stderr_path.string() + ".1")) {
        ++kept;
        EXPECT_TRUE(fs::exists(c.stderr_path)) << c.stderr_path;
        EXPECT_FALSE(text_of(c.stderr_path.string() + ".1").empty()) << c.stderr_path << ".1";
        EXPECT_TRUE(fs::exists(c.stdout_path.string() + ".1")) << c.stdout_path;
      }
  EXPECT_GE(kept, 1) << "the runner was stopped while a job ran; its first log is gone";
  for (const auto& j : jobs) EXPECT_TRUE(fs::exists(j.record)) << j.id << "\n" << again.stderr_text();
  // Every record counts its CPU time; a job stopped mid-way adds that of its first start, which it
  // kept in its run folder.
  for (const auto& j : jobs) {
    const json r = experiment::read_json(j.record);
    EXPECT_GT(r.value("cpu_seconds", 0.0), 0.0) << j.id;
    EXPECT_FALSE(r.contains("cpu_seconds_partial")) << j.id;
    const fs::path earlier = j.run_dir / "cpu-seconds.json";
    if (fs::exists(first_start_log(j))) {
      EXPECT_GT(r.value("cpu_seconds", 0.0), experiment::read_json(earlier).value("cpu_seconds", -1.0)) << j.id;
    }
  }
  for (const auto& [record, time] : written) EXPECT_EQ(fs::last_write_time(record), time) << record << " was redone";
  // A finished experiment does nothing more.
  Process nothing(kExperiment, {"run", description}, dir, "run-3");
  ASSERT_EQ(nothing.wait(60s).value_or(-1), 0) << nothing.stderr_text();
  EXPECT_NE(nothing.stderr_text().find("0 jobs to do"), std::string::npos) << nothing.stderr_text();

  const json learn = experiment::read_json(jobs[3].record);  // hipode, seed 0
  EXPECT_EQ(learn["condition"], "hipode");
  EXPECT_EQ(learn["steps"], 300);
  EXPECT_EQ(learn["evaluations"].size(), 3u);
  EXPECT_EQ(learn["real_transitions"], 5000);
  EXPECT_EQ(learn["synthetic_transitions"], 2500);
  EXPECT_FALSE(learn["commit"].get<std::string>().empty());
  // Beside the runner's checkout, the commit hipode-learn was built from (this build's stamp).
  EXPECT_EQ(learn["built_from"], json({{"hipode-learn", runtime::build_commit()}})) << learn.dump();
  // The jobs ran copies of the programs, made once the runner held its lock: a build made
  // meanwhile cannot change a running experiment.
  const fs::path copies = e.work_dir / "bin";
  EXPECT_EQ(learn["command"][0], (copies / "hipode-learn").string()) << learn["command"].dump();
  EXPECT_TRUE(fs::exists(copies / "hipode-augment"));
  EXPECT_FALSE(fs::exists(copies / "hipode-experiment")) << "only what the jobs run";
  const json synthetic = experiment::read_json(jobs[1].record);
  EXPECT_TRUE(synthetic["fidelity"].contains("rows_measured")) << synthetic.dump();
  EXPECT_GT(synthetic["augment"].value("accepted", 0), 2500);
  const json real = experiment::read_json(jobs[0].record);
  EXPECT_LT(real["fidelity"]["restorable"]["state"]["median"].get<double>(), 1e-4) << real.dump();

  // The synthetic file, deleted, is made again when a learner needs it, and must match its record.
  fs::remove(jobs[1].data_file);
  fs::remove(jobs[5].record);
  Process remade(kExperiment, {"run", description, "--nice", "0"}, dir, "run-4");
  ASSERT_EQ(remade.wait(180s).value_or(-1), 0) << remade.stderr_text();
  EXPECT_TRUE(fs::exists(jobs[1].data_file));
  EXPECT_EQ(fs::last_write_time(jobs[1].record), written.count(jobs[1].record) ? written[jobs[1].record]
                                                                                 : fs::last_write_time(jobs[1].record));

  Process report(kExperiment, {"report", description}, dir, "report");
  ASSERT_EQ(report.wait(60s).value_or(-1), 0) << report.stderr_text();
  const std::string md = text_of(e.results_dir / "report.md");
  EXPECT_NE(md.find("4 of 4 learner runs have a record"), std::string::npos) << md;
  EXPECT_NE(md.find("| td3bc | hipode - real | hopper-random | 2 |"), std::string::npos) << md;
  EXPECT_NE(md.find(std::string("the programs were built from: `") + runtime::build_commit() + "`.\n"),
            std::string::npos)
      << md;
  EXPECT_TRUE(fs::exists(e.results_dir / "plots" / "curves-hopper-random-td3bc.png"));
  const json remade_record = experiment::read_json(jobs[1].record);
  EXPECT_TRUE(remade_record.contains("machine")) << "records say which CPU and ISA made them";
  EXPECT_EQ(remade_record["machine"].value("build_isa", "?"), HIPODE_BUILD_ISA) << remade_record["machine"].dump();
  EXPECT_EQ(remade_record["machine"].value("arithmetic", "?"), runtime::arithmetic()) << remade_record["machine"].dump();

  // A data file at hand that is not the one its record describes (another machine made it, or
  // other code) is refused before anything starts, naming it: its results and the recorded ones
  // cannot be mixed.
  {
    std::fstream f(jobs[1].data_file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(-16, std::ios::end);
    const char c = char(f.get());
    f.seekp(-16, std::ios::end);
    f.put(char(c ^ 0x5a));
  }
  fs::remove(jobs[5].record);
  Process refused(kExperiment, {"run", description, "--nice", "0"}, dir, "run-5");
  EXPECT_NE(refused.wait(60s).value_or(-1), 0);
  EXPECT_NE(refused.stderr_text().find(jobs[1].data_file.string() + " is not the file its record"), std::string::npos)
      << refused.stderr_text();
  EXPECT_FALSE(fs::exists(jobs[5].record)) << "nothing ran";

  // A record made by another build (another arithmetic) is refused too, naming the record: its
  // score cannot be checked against anything and would be averaged with this build's. Another
  // instruction set of the same arithmetic (an x86-64-v4 build beside this one) is not another build.
  {
    std::fstream f(jobs[1].data_file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(-16, std::ios::end);
    const char c = char(f.get());
    f.seekp(-16, std::ios::end);
    f.put(char(c ^ 0x5a));  // the file its record describes again
  }
  json other_build = experiment::read_json(jobs[2].record);
  other_build["machine"]["build_isa"] = "x86-64-v2";
  other_build["machine"]["arithmetic"] = "x86-64-v2 2";
  std::ofstream(jobs[2].record) << other_build.dump(1);
  Process mixed(kExperiment, {"run", description, "--nice", "0"}, dir, "run-6");
  EXPECT_NE(mixed.wait(60s).value_or(-1), 0);
  EXPECT_NE(mixed.stderr_text().find(jobs[2].record.string() + " was made by another build"), std::string::npos)
      << mixed.stderr_text();
  EXPECT_FALSE(fs::exists(jobs[5].record)) << "nothing ran";

  // A run folder another build started is not resumed: its checkpoints would make a run that is
  // neither build's. The job fails naming the folder; the others are untouched.
  other_build["machine"]["build_isa"] = std::string(HIPODE_BUILD_ISA) == "x86-64-v4" ? "x86-64-v3" : "x86-64-v4";
  other_build["machine"]["arithmetic"] = runtime::arithmetic();
  std::ofstream(jobs[2].record) << other_build.dump(1);
  const fs::path mark = jobs[5].run_dir / "build.json";
  ASSERT_TRUE(fs::exists(mark)) << "the runner marks each run folder with its build";
  json started_by = experiment::read_json(mark);
  started_by["compiler"] = "99.0.0";
  std::ofstream(mark) << started_by.dump();
  Process foreign(kExperiment, {"run", description, "--nice", "0"}, dir, "run-7");
  EXPECT_EQ(foreign.wait(60s).value_or(-1), 1) << foreign.stderr_text();
  EXPECT_NE(foreign.stderr_text().find(jobs[5].run_dir.string() + " was started by another build"), std::string::npos)
      << foreign.stderr_text();
  EXPECT_FALSE(fs::exists(jobs[5].record));
}

// A runner killed outright (SIGKILL) leaves no job running (each job gets SIGTERM when its parent
// dies, and checkpoints); the next run resumes the learner from its checkpoint and finishes.
TEST(ExperimentRun, ARunnerKilledOutrightLeavesNoJobRunningAndTheNextRunResumes) {
  const std::string dir = make_log_dir(test_name());
  const std::string text = "name: killed\n"
                           "datasets: [hopper-random]\n"
                           "dataset_scale: 0.005\n"
                           "conditions: {real: {}}\n"
                           "learners: {td3bc: {algo: td3bc}}\n"
                           "seeds: [0]\n"
                           "budget: {learn_steps: 1000, eval_every: 100, eval_episodes: 1}\n"
                           "data_dir: " + dir + "/data\nwork_dir: " + dir + "/work\nresults_dir: " + dir + "/results\n";
  const std::string description = write_description(dir, text);
  const auto e = experiment::load_experiment(description);
  const auto jobs = experiment::plan(e, HIPODE_BIN_DIR);
  ASSERT_EQ(jobs.size(), 2u);
  // The learner checkpoints at every evaluation: the runner is killed after the first (step 100),
  // 900 steps before the end. The waits are hang detectors: under stress-ng --cpu 2 this learner
  // made 22 steps/s, and a 4000-step budget did not finish within the 120 s it was once given.
  const fs::path checkpoint = jobs[1].run_dir / "checkpoint.ckpt";
  int learner_pid = 0;
  {
    Process runner(kExperiment, {"run", description, "--nice", "0"}, dir, "run-1");
    const auto deadline = std::chrono::steady_clock::now() + 120s * hipode::testing::time_scale();
    while (!fs::exists(checkpoint) && runner.running() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(20ms);
    ASSERT_TRUE(fs::exists(checkpoint)) << runner.stderr_text();
    const json state = experiment::read_json(e.work_dir / "runner.json");
    ASSERT_EQ(state["running"].size(), 1u) << state.dump();
    learner_pid = state["running"][0]["pid"].get<int>();
    runner.kill(SIGKILL);
    runner.wait(10s);
  }
  const auto deadline = std::chrono::steady_clock::now() + 20s * hipode::testing::time_scale();
  while (process_running(learner_pid) && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(50ms);
  ASSERT_FALSE(process_running(learner_pid)) << "the learner outlived its runner";
  // Its start is still open in the job's CPU file: it never ended in a runner's hands, so the next
  // start knows that one's CPU time is lost, whatever starts came before it.
  EXPECT_TRUE(experiment::read_json(jobs[1].run_dir / "cpu-seconds.json").value("start_open", false));
  Process again(kExperiment, {"run", description, "--nice", "0"}, dir, "run-2");
  ASSERT_EQ(again.wait(240s).value_or(-1), 0) << again.stderr_text();
  const json record = experiment::read_json(jobs[1].record);
  EXPECT_GT(record["resumed_from"].get<int>(), 0) << record.dump();
  // The killed start's CPU time died with its runner: the record says it counts only the rest.
  EXPECT_EQ(record.value("cpu_seconds_partial", false), true) << record.dump();
  EXPECT_GT(record.value("cpu_seconds", 0.0), 0.0) << record.dump();
  EXPECT_EQ(record["steps"], 1000);
  EXPECT_EQ(record["evaluations"].size(), 10u);
}
