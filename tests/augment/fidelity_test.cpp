// Fidelity against the true simulator (augmenters/fidelity): real transitions of every task
// measure about 0 (which validates restoring the state from s), planted errors in s', rewards and
// terminals are measured as planted, bad input is refused by name; hipode-fidelity as a process.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "actors/rollout.hpp"
#include "data/d4rl_hdf5.hpp"
#include "fidelity/fidelity.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"
#include "tasks/task.hpp"

namespace hipode::fidelity {
namespace {

using namespace std::chrono_literals;

constexpr std::size_t kRows = 3000;

TEST(FidelityRealData, EveryTaskMeasuresAboutZero) {
  for (const char* name : {"hopper", "halfcheetah", "walker2d"}) {
    SCOPED_TRACE(name);
    const auto task = tasks::Task::make(name);
    const data::Dataset d = actors::record_random_rows(task, kRows, 11, false);
    const FidelityReport r = measure_fidelity(task, d, {}, 0);
    std::printf("[ fidelity ] %s real, %zu rows (%zu restorable, %zu with a clipped velocity): state error median "
                "%.3g mean %.3g p90 %.3g, reward mean abs error %.3g; clipped rows: state error median %.3g\n",
                name, r.rows_measured, r.restorable.rows, r.clipped.rows, r.restorable.state_error_median,
                r.restorable.state_error_mean, r.restorable.state_error_p90, r.restorable.reward_mean_abs_error,
                r.clipped.state_error_median);
    EXPECT_EQ(r.rows_in_file, kRows);
    EXPECT_EQ(r.rows_measured, kRows);
    EXPECT_EQ(r.nan_rows + r.unstable_rows, 0u);
    EXPECT_EQ(r.std_source, "file");
    ASSERT_GT(r.restorable.rows, 500u);
    const RowFigures& f = r.restorable;
    EXPECT_LT(f.state_error_median, 1e-4);
    EXPECT_LT(f.state_error_p90, 1e-4);
    EXPECT_EQ(f.state_error_fraction_over_0_1, 0.0);
    EXPECT_LT(f.reward_mean_abs_error, 1e-4);
    EXPECT_NEAR(f.reward_true_mean, f.reward_file_mean, 1e-4);
    EXPECT_EQ(f.rule_on_true_next.false_terminals + f.rule_on_true_next.missed_terminals, 0u);
    EXPECT_EQ(f.rule_on_file_next.false_terminals + f.rule_on_file_next.missed_terminals, 0u);
    EXPECT_EQ(f.rule_on_true_next.rule_terminals, f.file_terminals);
    if (r.task != "halfcheetah") {
      EXPECT_GT(f.file_terminals, 0u);  // random hoppers and walkers fall
    }
  }
}

TEST(FidelityRealData, HopperRewardIsExact) {
  const auto task = tasks::Task::make("hopper");
  const FidelityReport r = measure_fidelity(task, actors::record_random_rows(task, kRows, 12, false), {}, 0);
  // The reward from a state restored from float32: off by float32 rounding only.
  EXPECT_LT(r.restorable.reward_mean_abs_error, 1e-6);
  EXPECT_EQ(r.clipped.rows, 0u);
}

TEST(FidelityPlanted, HalfAStdOnOneDimensionIsMeasured) {
  const auto task = tasks::Task::make("hopper");
  data::Dataset d = actors::record_random_rows(task, kRows, 13, false);
  const std::vector<float> std = observation_std(d);
  constexpr std::size_t kDim = 5;  // the x velocity: far from the health rule's bounds
  const std::size_t dims = d.shape.observation_dim;
  for (std::size_t i = 0; i < d.size(); ++i) d.next_observations[i * dims + kDim] += 0.5f * std[kDim];
  const FidelityReport r = measure_fidelity(task, d, std, 0);
  EXPECT_EQ(r.std_source, "reference");
  const RowFigures& f = r.restorable;
  for (std::size_t k = 0; k < dims; ++k)
    EXPECT_NEAR(f.state_error_median_per_dim[k], k == kDim ? 0.5 : 0.0, 1e-4) << "dim " << k;
  EXPECT_NEAR(f.state_error_median, 0.5 / double(dims), 1e-4);  // the row mean over 11 dims
  EXPECT_EQ(f.state_error_fraction_over_0_1, 0.0);
  EXPECT_EQ(f.rule_on_file_next.false_terminals + f.rule_on_file_next.missed_terminals, 0u);
}

// How far rows move and how hard they push: uniform random actions in [-1, 1] have a mean |a| of
// 1/2 and 5% of their entries within 5% of a bound; a file whose rows move half as far as the
// simulator (s' - s halved) measures half its true step; actions at the bound are all saturated.
TEST(FidelityPlanted, StepsAndActionsDescribeTheRows) {
  const auto task = tasks::Task::make("halfcheetah");  // no clip, no terminal: every row restorable
  data::Dataset d = actors::record_random_rows(task, kRows, 14, false);
  const FidelityReport real = measure_fidelity(task, d, {}, 0);
  const RowFigures& f = real.restorable;
  ASSERT_EQ(f.rows, kRows);
  EXPECT_GT(f.step_true_mean, 0.05);
  EXPECT_NEAR(f.step_file_mean, f.step_true_mean, 1e-5);
  EXPECT_NEAR(f.action_mean_abs, 0.5, 0.02);           // 18 000 entries: sd of the mean 0.002
  EXPECT_NEAR(f.action_saturated_fraction, 0.05, 0.01);  // sd 0.0016

  const std::size_t dims = d.shape.observation_dim;
  for (std::size_t i = 0; i < d.size() * dims; ++i)
    d.next_observations[i] = d.observations[i] + 0.5f * (d.next_observations[i] - d.observations[i]);
  const std::vector<float> std = observation_std(d);  // s unchanged: the same std as above
  const FidelityReport half = measure_fidelity(task, d, std, 0);
  EXPECT_NEAR(half.restorable.step_file_mean, 0.5 * f.step_true_mean, 1e-4);
  EXPECT_NEAR(half.restorable.step_true_mean, f.step_true_mean, 1e-9);

  for (float& a : d.actions) a = a < 0 ? -1.0f : 1.0f;
  const FidelityReport pushed = measure_fidelity(task, d, std, 0);
  EXPECT_DOUBLE_EQ(pushed.restorable.action_mean_abs, 1.0);
  EXPECT_DOUBLE_EQ(pushed.restorable.action_saturated_fraction, 1.0);
  const auto j = pushed.to_json();
  EXPECT_EQ(j["restorable"]["action"]["saturated_fraction"], 1.0);
  EXPECT_TRUE(j["restorable"]["step"].contains("true_mean"));
}

TEST(FidelityPlanted, WrongRewardAndFlippedTerminalsAreCounted) {
  const auto task = tasks::Task::make("hopper");
  data::Dataset d = actors::record_random_rows(task, kRows, 14, false);
  std::size_t healthy_row = 0, terminal_row = 0, terminals = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    terminals += d.terminals[i];
    if (d.terminals[i]) terminal_row = i;
  }
  ASSERT_GT(terminals, 1u);
  while (d.terminals[healthy_row]) ++healthy_row;
  d.rewards[100] += 1.5f;
  d.terminals[healthy_row] = 1;
  d.terminals[terminal_row] = 0;
  const RowFigures f = measure_fidelity(task, d, {}, 0).restorable;
  EXPECT_NEAR(f.reward_mean_abs_error, 1.5 / kRows, 1e-6);
  EXPECT_NEAR(f.reward_mean_signed_error, 1.5 / kRows, 1e-6);
  EXPECT_NEAR(f.reward_file_mean - f.reward_true_mean, 1.5 / kRows, 1e-6);
  EXPECT_EQ(f.file_terminals, terminals);
  EXPECT_EQ(f.rule_on_true_next.rule_terminals, terminals);
  EXPECT_EQ(f.rule_on_true_next.false_terminals, 1u);
  EXPECT_EQ(f.rule_on_true_next.missed_terminals, 1u);
  EXPECT_EQ(f.rule_on_file_next.false_terminals, 1u);
  EXPECT_EQ(f.rule_on_file_next.missed_terminals, 1u);
  const nlohmann::json j = measure_fidelity(task, d, {}, 0).to_json();
  EXPECT_EQ(j["restorable"]["terminal"]["false_terminals"], 1);
  EXPECT_EQ(j["restorable"]["terminal"]["rule_on_file_next"]["missed_terminals"], 1);
}

TEST(FidelityInput, WrongDimsAreNamed) {
  const data::Dataset cheetah = actors::record_random_rows(tasks::Task::make("halfcheetah"), 50, 1, false);
  try {
    measure_fidelity(tasks::Task::make("hopper"), cheetah, {}, 0);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "task 'hopper' has observations of 11 and actions of 3 dims; the transitions have 17 and 6");
  }
  const auto hopper = tasks::Task::make("hopper");
  const std::vector<float> wrong_std(17, 1.0f);
  EXPECT_THROW(measure_fidelity(hopper, actors::record_random_rows(hopper, 50, 1, false), wrong_std, 0),
               std::invalid_argument);
}

TEST(FidelityInput, NanRowsAreCountedAndSkippedAndMaxRowsSubsamples) {
  const auto task = tasks::Task::make("hopper");
  data::Dataset d = actors::record_random_rows(task, kRows, 15, false);
  d.observations[7 * 11 + 2] = std::numeric_limits<float>::quiet_NaN();
  d.rewards[9] = std::numeric_limits<float>::infinity();
  const FidelityReport all = measure_fidelity(task, d, {}, 0);
  EXPECT_EQ(all.nan_rows, 2u);
  EXPECT_EQ(all.first_nan_row, 7u);
  EXPECT_EQ(all.rows_measured, kRows - 2);
  EXPECT_LT(all.restorable.state_error_median, 1e-4);
  EXPECT_TRUE(std::isfinite(all.obs_std[2]));  // the NaN row is left out of the file's std too

  const FidelityReport some = measure_fidelity(task, d, {}, 100);
  EXPECT_EQ(some.rows_selected, 100u);
  EXPECT_EQ(some.rows_measured + some.nan_rows, 100u);
  EXPECT_EQ(evenly_spaced_rows(10, 4), (std::vector<std::size_t>{0, 2, 5, 7}));
  EXPECT_EQ(evenly_spaced_rows(3, 0), (std::vector<std::size_t>{0, 1, 2}));
  EXPECT_EQ(evenly_spaced_rows(3, 10), (std::vector<std::size_t>{0, 1, 2}));
}

// A state MuJoCo finds unstable is reset by mj_step, not integrated: the row is counted, not measured.
TEST(FidelityInput, UnstableStatesAreCountedApart) {
  static int warnings = 0;
  auto* const previous = mju_user_warning;
  mju_user_warning = [](const char*) { ++warnings; };  // MuJoCo's default prints on stdout and writes a log file
  const auto task = tasks::Task::make("hopper");
  data::Dataset d = actors::record_random_rows(task, 200, 16, false);
  for (std::size_t k = 5; k < 11; ++k) d.observations[50 * 11 + k] = 1e6f;  // every velocity of row 50
  const FidelityReport r = measure_fidelity(task, d, {}, 0);
  mju_user_warning = previous;
  EXPECT_EQ(r.unstable_rows, 1u);
  EXPECT_EQ(r.first_unstable_row, 50u);
  EXPECT_EQ(r.rows_measured, 199u);
  EXPECT_GT(warnings, 0);
  EXPECT_LT(r.restorable.state_error_median, 1e-4);
}

TEST(FidelityProcess, JsonReportOfAFileAndErrorsByName) {
  using testing::bin;
  const std::string logs = testing::make_log_dir(testing::test_name());
  const std::string file = logs + "/hopper-random.hdf5";
  data::write_d4rl(file, testing::random_hopper(2000, 3));
  {
    testing::Process p(bin("hipode-fidelity"), {"--in", file, "--reference", file, "--max-rows", "500", "--json"},
                       logs, "json");
    testing::DumpOnFailure dump{&p};
    ASSERT_EQ(p.wait(30s), 0);
    const std::string out = p.stdout_text();
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << "the JSON object is all of stdout";
    const nlohmann::json j = nlohmann::json::parse(out);
    EXPECT_EQ(j["task"], "hopper");  // from the file's metadata
    EXPECT_EQ(j["rows_in_file"], 2000);
    EXPECT_EQ(j["rows_measured"], 500);
    EXPECT_EQ(j["std_source"], "reference");
    EXPECT_LT(j["restorable"]["state"]["median"].get<double>(), 1e-4);
    EXPECT_EQ(j["restorable"]["state"]["median_per_dim"].size(), 11u);
  }
  {
    testing::Process p(bin("hipode-fidelity"), {"--in", file, "--task", "walker2d"}, logs, "dims");
    EXPECT_EQ(p.wait(30s), 2);
    EXPECT_NE(p.stderr_text().find(file + ": task 'walker2d' has observations of 17"), std::string::npos)
        << p.stderr_text();
  }
  {
    testing::Process p(bin("hipode-fidelity"), {"--in", logs + "/missing.hdf5"}, logs, "missing");
    EXPECT_EQ(p.wait(30s), 2);
    EXPECT_NE(p.stderr_text().find("missing.hdf5"), std::string::npos) << p.stderr_text();
  }
}

}  // namespace
}  // namespace hipode::fidelity
