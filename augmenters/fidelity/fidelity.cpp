#include "fidelity/fidelity.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "stats/statistics.hpp"

namespace hipode::fidelity {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool all_finite(std::span<const float> values) {
  return std::all_of(values.begin(), values.end(), [](float v) { return std::isfinite(v); });
}

// Collects one set of rows; figures() summarizes them.
class RowAccumulator {
 public:
  explicit RowAccumulator(std::size_t obs_dim) : dim_errors_(obs_dim) {}

  // dim_error (obs): |s'_file - s'_true| / std of each dimension; file_step, true_step: the row's
  // |s' - s| / std, its dimensions' mean; action_abs: the sum of |a| over the row's entries and
  // saturated, how many are within 5% of their bound.
  void add(std::span<const double> dim_error, double file_step, double true_step, double action_abs,
           std::size_t saturated, std::size_t action_dim, double file_reward, double true_reward, bool file_terminal,
           bool true_next_terminal, bool file_next_terminal) {
    double sum = 0;
    for (std::size_t k = 0; k < dim_error.size(); ++k) {
      dim_errors_[k].push_back(dim_error[k]);
      sum += dim_error[k];
    }
    row_errors_.push_back(sum / static_cast<double>(dim_error.size()));
    file_steps_.push_back(file_step);
    true_steps_.push_back(true_step);
    action_abs_sum_ += action_abs;
    saturated_ += saturated;
    action_entries_ += action_dim;
    reward_errors_.push_back(file_reward - true_reward);
    true_rewards_.push_back(true_reward);
    file_rewards_.push_back(file_reward);
    file_terminals_ += file_terminal;
    count(rule_on_true_next_, file_terminal, true_next_terminal);
    count(rule_on_file_next_, file_terminal, file_next_terminal);
  }

  RowFigures figures() const {
    RowFigures f;
    f.rows = row_errors_.size();
    f.file_terminals = file_terminals_;
    f.rule_on_true_next = rule_on_true_next_;
    f.rule_on_file_next = rule_on_file_next_;
    if (f.rows == 0) {
      for (double* x : {&f.state_error_median, &f.state_error_mean, &f.state_error_p90,
                        &f.state_error_fraction_over_0_1, &f.reward_mean_abs_error, &f.reward_mean_signed_error,
                        &f.reward_true_mean, &f.reward_file_mean, &f.step_file_mean, &f.step_true_mean,
                        &f.action_mean_abs, &f.action_saturated_fraction})
        *x = kNaN;
      f.state_error_median_per_dim.assign(dim_errors_.size(), kNaN);
      return f;
    }
    f.state_error_median = stats::median(row_errors_);
    f.state_error_mean = stats::mean(row_errors_);
    f.state_error_p90 = stats::quantile(row_errors_, 0.9);
    f.state_error_fraction_over_0_1 =
        static_cast<double>(std::count_if(row_errors_.begin(), row_errors_.end(), [](double e) { return e > 0.1; })) /
        static_cast<double>(f.rows);
    for (const auto& errors : dim_errors_) f.state_error_median_per_dim.push_back(stats::median(errors));
    std::vector<double> abs_errors(reward_errors_.size());
    std::transform(reward_errors_.begin(), reward_errors_.end(), abs_errors.begin(),
                   [](double e) { return std::abs(e); });
    f.reward_mean_abs_error = stats::mean(abs_errors);
    f.reward_mean_signed_error = stats::mean(reward_errors_);
    f.reward_true_mean = stats::mean(true_rewards_);
    f.reward_file_mean = stats::mean(file_rewards_);
    f.step_file_mean = stats::mean(file_steps_);
    f.step_true_mean = stats::mean(true_steps_);
    f.action_mean_abs = action_abs_sum_ / static_cast<double>(action_entries_);
    f.action_saturated_fraction = static_cast<double>(saturated_) / static_cast<double>(action_entries_);
    return f;
  }

 private:
  static void count(TerminalCounts& c, bool file_terminal, bool rule_terminal) {
    c.rule_terminals += rule_terminal;
    c.false_terminals += file_terminal && !rule_terminal;
    c.missed_terminals += rule_terminal && !file_terminal;
  }

  std::vector<std::vector<double>> dim_errors_;  // (obs) x rows
  std::vector<double> row_errors_, reward_errors_, true_rewards_, file_rewards_, file_steps_, true_steps_;
  double action_abs_sum_ = 0;
  std::size_t saturated_ = 0, action_entries_ = 0;
  std::size_t file_terminals_ = 0;
  TerminalCounts rule_on_true_next_, rule_on_file_next_;
};

nlohmann::json terminal_json(const TerminalCounts& c) {
  return {{"rule_terminals", c.rule_terminals},
          {"false_terminals", c.false_terminals},
          {"missed_terminals", c.missed_terminals}};
}

nlohmann::json optional_row(const std::optional<std::size_t>& row) {
  return row ? nlohmann::json(*row) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json RowFigures::to_json() const {
  return {{"rows", rows},
          {"state",
           {{"median", state_error_median},
            {"mean", state_error_mean},
            {"p90", state_error_p90},
            {"fraction_over_0.1", state_error_fraction_over_0_1},
            {"median_per_dim", state_error_median_per_dim}}},
          {"reward",
           {{"mean_abs_error", reward_mean_abs_error},
            {"mean_signed_error", reward_mean_signed_error},
            {"true_mean", reward_true_mean},
            {"file_mean", reward_file_mean}}},
          {"step", {{"file_mean", step_file_mean}, {"true_mean", step_true_mean}}},
          {"action", {{"mean_abs", action_mean_abs}, {"saturated_fraction", action_saturated_fraction}}},
          {"terminal",
           {{"file_terminals", file_terminals},
            {"true_terminals", rule_on_true_next.rule_terminals},
            {"false_terminals", rule_on_true_next.false_terminals},
            {"missed_terminals", rule_on_true_next.missed_terminals},
            {"rule_on_file_next", terminal_json(rule_on_file_next)}}}};
}

nlohmann::json FidelityReport::to_json() const {
  return {{"task", task},
          {"rows_in_file", rows_in_file},
          {"rows_selected", rows_selected},
          {"rows_measured", rows_measured},
          {"nan_rows", nan_rows},
          {"first_nan_row", optional_row(first_nan_row)},
          {"unstable_rows", unstable_rows},
          {"first_unstable_row", optional_row(first_unstable_row)},
          {"clipped_rows", clipped.rows},
          {"std_source", std_source},
          {"obs_std", obs_std},
          {"restorable", restorable.to_json()},
          {"clipped", clipped.to_json()},
          {"seconds", seconds}};
}


std::vector<float> observation_std(const data::Dataset& dataset) {
  const std::size_t dim = dataset.shape.observation_dim;
  // Two passes in double: the mean, then squared deviations (no cancellation).
  std::vector<double> mean(dim, 0.0), var(dim, 0.0);
  std::size_t n = 0;
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const auto obs = dataset.observation(i);
    if (!all_finite(obs)) continue;
    for (std::size_t k = 0; k < dim; ++k) mean[k] += obs[k];
    ++n;
  }
  for (double& m : mean) m /= static_cast<double>(std::max<std::size_t>(n, 1));
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const auto obs = dataset.observation(i);
    if (!all_finite(obs)) continue;
    for (std::size_t k = 0; k < dim; ++k) var[k] += (obs[k] - mean[k]) * (obs[k] - mean[k]);
  }
  std::vector<float> std(dim);
  for (std::size_t k = 0; k < dim; ++k)
    std[k] = static_cast<float>(std::max(std::sqrt(var[k] / static_cast<double>(std::max<std::size_t>(n, 1))), 1e-3));
  return std;
}

std::vector<std::size_t> evenly_spaced_rows(std::size_t rows, std::size_t max_rows) {
  const std::size_t count = max_rows == 0 ? rows : std::min(rows, max_rows);
  std::vector<std::size_t> selected(count);
  for (std::size_t k = 0; k < count; ++k) selected[k] = k * rows / count;
  return selected;
}

FidelityReport measure_fidelity(const std::shared_ptr<const tasks::Task>& task, const data::Dataset& transitions,
                                std::span<const float> reference_obs_std, std::size_t max_rows) {
  const auto start = std::chrono::steady_clock::now();
  const tasks::TaskFacts& facts = task->facts();
  const std::size_t obs_dim = static_cast<std::size_t>(task->observation_dim());
  const std::size_t act_dim = static_cast<std::size_t>(task->action_dim());
  if (transitions.shape.observation_dim != obs_dim || transitions.shape.action_dim != act_dim)
    throw std::invalid_argument("task '" + task->name() + "' has observations of " + std::to_string(obs_dim) +
                                " and actions of " + std::to_string(act_dim) + " dims; the transitions have " +
                                std::to_string(transitions.shape.observation_dim) + " and " +
                                std::to_string(transitions.shape.action_dim));
  if (!reference_obs_std.empty() && reference_obs_std.size() != obs_dim)
    throw std::invalid_argument("the reference std has " + std::to_string(reference_obs_std.size()) +
                                " dims; task '" + task->name() + "' has observations of " + std::to_string(obs_dim));
  for (std::size_t k = 0; k < reference_obs_std.size(); ++k)
    if (!(reference_obs_std[k] > 0) || !std::isfinite(reference_obs_std[k]))
      throw std::invalid_argument("the reference std of dim " + std::to_string(k) + " is " +
                                  std::to_string(reference_obs_std[k]) + "; it must be finite and positive");

  FidelityReport report;
  report.task = task->name();
  report.rows_in_file = transitions.size();
  report.std_source = reference_obs_std.empty() ? "file" : "reference";
  report.obs_std = reference_obs_std.empty() ? observation_std(transitions)
                                             : std::vector<float>(reference_obs_std.begin(), reference_obs_std.end());
  const std::vector<std::size_t> rows = evenly_spaced_rows(transitions.size(), max_rows);
  report.rows_selected = rows.size();

  // set_state clears the episode's end, so one Episode serves every row (its step counter, and
  // so its truncation, is meaningless here). Its solver warm start carries over from the previous
  // row; that changes nothing measurable (a row restored from the f64 state reproduces bit for bit).
  tasks::Episode episode(task);
  const std::size_t nq = static_cast<std::size_t>(task->nq()), nv = static_cast<std::size_t>(task->nv());
  std::vector<double> qpos(nq), qvel(nv), file_next_qpos(nq), file_next_qvel(nv), dim_error(obs_dim);
  RowAccumulator restorable(obs_dim), clipped(obs_dim);
  for (const std::size_t row : rows) {
    const auto s = transitions.observation(row), s_next = transitions.next_observation(row);
    const auto a = transitions.action(row);
    const float file_reward = transitions.rewards[row];
    if (!all_finite(s) || !all_finite(a) || !all_finite(s_next) || !std::isfinite(file_reward)) {
      if (!report.nan_rows++) report.first_nan_row = row;
      continue;
    }
    tasks::state_from_observation(s, qpos, qvel);
    const int warnings_before = tasks::instability_warnings(*episode.data());
    episode.set_state(qpos, qvel);
    const tasks::StepResult step = episode.step(a);
    if (tasks::instability_warnings(*episode.data()) != warnings_before) {
      if (!report.unstable_rows++) report.first_unstable_row = row;
      continue;
    }
    // Against the true values rounded as the file stores them (f32): a perfect file measures 0.
    const auto true_next = episode.observation();
    double file_step = 0, true_step = 0;
    for (std::size_t k = 0; k < obs_dim; ++k) {
      const double true_k = double(static_cast<float>(true_next[k]));
      dim_error[k] = std::abs(double(s_next[k]) - true_k) / report.obs_std[k];
      file_step += std::abs(double(s_next[k]) - double(s[k])) / report.obs_std[k];
      true_step += std::abs(true_k - double(s[k])) / report.obs_std[k];
    }
    double action_abs = 0;
    std::size_t saturated = 0;
    for (std::size_t i = 0; i < act_dim; ++i) {
      action_abs += std::abs(double(a[i]));
      const double low = task->ctrl_low(int(i)), high = task->ctrl_high(int(i)), margin = 0.05 * (high - low) / 2;
      saturated += (a[i] <= low + margin || a[i] >= high - margin) ? 1 : 0;
    }
    tasks::state_from_observation(s_next, file_next_qpos, file_next_qvel);
    const bool file_next_terminal =
        facts.terminate_when_unhealthy && !tasks::is_healthy(facts, file_next_qpos, file_next_qvel);
    const bool at_clip = std::any_of(qvel.begin(), qvel.end(), [&](double v) {
      return std::abs(v) >= facts.observation_velocity_clip;
    });
    (at_clip ? clipped : restorable)
        .add(dim_error, file_step / double(obs_dim), true_step / double(obs_dim), action_abs, saturated, act_dim,
             file_reward, static_cast<float>(step.reward), transitions.terminals[row] != 0, step.terminated,
             file_next_terminal);
  }
  report.restorable = restorable.figures();
  report.clipped = clipped.figures();
  report.rows_measured = report.restorable.rows + report.clipped.rows;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace hipode::fidelity
