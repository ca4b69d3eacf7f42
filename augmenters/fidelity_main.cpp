// hipode-fidelity: measures a D4RL-format file of transitions against the true simulator (set the
// state from s, apply a, compare s', r and terminal; augmenters/README.md, "Fidelity"). Prints a
// table, or with --json the report as one JSON object, the only thing on stdout.
// Exit code: 0 measured; 2 error (missing or bad file, unknown task, dims that do not fit the task,
// NaN/Inf rows: those are skipped in the figures, counted in the report, and named on stderr).
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <iostream>

#include "data/d4rl_hdf5.hpp"
#include "fidelity/fidelity.hpp"
#include "runtime/build_stamp.hpp"
#include "runtime/process_setup.hpp"
#include "streaming/dataset_stream.hpp"
#include "tasks/task.hpp"

using namespace hipode;

namespace {

std::string row_text(const std::optional<std::size_t>& row) { return row ? std::to_string(*row) : "-"; }

void print_table(const std::string& in_file, const std::string& reference_file, const fidelity::FidelityReport& r) {
  fmt::print("{}: task {}, state errors in std units of {}\n", in_file, r.task,
             reference_file.empty() ? "the file's own observations" : reference_file);
  fmt::print("rows: {} in the file, {} selected, {} measured ({} NaN/Inf, first {}; {} unstable, first {})\n",
             r.rows_in_file, r.rows_selected, r.rows_measured, r.nan_rows, row_text(r.first_nan_row), r.unstable_rows,
             row_text(r.first_unstable_row));
  const fidelity::RowFigures& a = r.restorable;
  const fidelity::RowFigures& c = r.clipped;
  fmt::print("{:<46}{:>14}{:>14}\n", "", "restorable s", "clipped s");
  auto line = [](const char* name, double x, double y) { fmt::print("{:<46}{:>14.4g}{:>14.4g}\n", name, x, y); };
  auto count = [](const char* name, std::size_t x, std::size_t y) { fmt::print("{:<46}{:>14}{:>14}\n", name, x, y); };
  count("rows", a.rows, c.rows);
  line("state error: median of the row means", a.state_error_median, c.state_error_median);
  line("state error: mean", a.state_error_mean, c.state_error_mean);
  line("state error: 90th percentile", a.state_error_p90, c.state_error_p90);
  line("state error: fraction of rows over 0.1", a.state_error_fraction_over_0_1, c.state_error_fraction_over_0_1);
  line("reward: mean abs error", a.reward_mean_abs_error, c.reward_mean_abs_error);
  line("reward: mean signed error (file - true)", a.reward_mean_signed_error, c.reward_mean_signed_error);
  line("reward: true mean", a.reward_true_mean, c.reward_true_mean);
  line("reward: file mean", a.reward_file_mean, c.reward_file_mean);
  count("terminals in the file", a.file_terminals, c.file_terminals);
  count("true terminals (rule on s'_true)", a.rule_on_true_next.rule_terminals, c.rule_on_true_next.rule_terminals);
  count("false terminals (file yes, s'_true healthy)", a.rule_on_true_next.false_terminals,
        c.rule_on_true_next.false_terminals);
  count("missed terminals (file no, s'_true unhealthy)", a.rule_on_true_next.missed_terminals,
        c.rule_on_true_next.missed_terminals);
  count("false terminals vs the rule on the file's s'", a.rule_on_file_next.false_terminals,
        c.rule_on_file_next.false_terminals);
  count("missed terminals vs the rule on the file's s'", a.rule_on_file_next.missed_terminals,
        c.rule_on_file_next.missed_terminals);
  fmt::print("median state error per dim (restorable): {:.4g}\n", fmt::join(a.state_error_median_per_dim, " "));
  fmt::print("std per dim: {:.4g}\n", fmt::join(r.obs_std, " "));
  fmt::print("{:.1f} s\n", r.seconds);
}

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Fidelity of a D4RL-format file of transitions against the true simulator: for each row the MuJoCo state is\n"
      "set from s (qpos = [0, s[:nq-1]], qvel = s[nq-1:]), a is applied for the frame skip, and the file's s' is\n"
      "compared with the true s' (per dimension, in std units of --reference's observations, or the file's own),\n"
      "its reward with the task's reward rule, its terminal with the health rule. Rows whose s has a velocity at\n"
      "the observation clip are measured apart. Real data measures about 0. See augmenters/README.md."};
  app.set_version_flag("--version", hipode::runtime::version_text("hipode-fidelity"));
  std::string in_file, reference_file, task_name;
  std::size_t max_rows = 100000;
  bool json = false;
  app.add_option("--in", in_file, "D4RL HDF5 file of the transitions to check")->required();
  app.add_option("--reference", reference_file, "the real dataset (D4RL HDF5): its observation std scales the errors");
  app.add_option("--task", task_name, "hopper, halfcheetah or walker2d (default: from the file's metadata)");
  app.add_option("--max-rows", max_rows, "measure this many evenly spaced rows (0: all)")->capture_default_str();
  app.add_flag("--json", json, "print the report as one JSON object, the only thing on stdout");
  CLI11_PARSE(app, argc, argv);
  // MuJoCo prints its warnings (an unstable state) on stdout and into MUJOCO_LOG.TXT in the
  // working directory; they belong on stderr, stdout is the report's.
  mju_user_warning = [](const char* message) { std::cerr << "hipode-fidelity: MuJoCo: " << message << std::endl; };

  try {
    data::ReadOptions read;
    read.check_finite = false;  // NaN/Inf rows are counted, skipped and named below
    const data::Dataset transitions = data::read_d4rl(in_file, read);
    if (task_name.empty()) task_name = streaming::task_from_metadata(transitions);
    if (task_name.empty())
      throw std::runtime_error(in_file + ": no task in its metadata (task, env_name, env, environment); give --task");
    const auto task = tasks::Task::make(task_name);
    std::vector<float> reference_std;
    if (!reference_file.empty()) {
      const data::Dataset reference = data::read_d4rl(reference_file);
      if (reference.shape.observation_dim != static_cast<std::size_t>(task->observation_dim()))
        throw std::runtime_error(fmt::format("{}: observations of {} dims; task '{}' has {}", reference_file,
                                             reference.shape.observation_dim, task->name(),
                                             task->observation_dim()));
      reference_std = fidelity::observation_std(reference);
    }
    fidelity::FidelityReport report;
    try {
      report = fidelity::measure_fidelity(task, transitions, reference_std, max_rows);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(in_file + ": " + e.what());
    }
    if (json)
      std::cout << report.to_json().dump() << std::endl;
    else
      print_table(in_file, reference_file, report);
    if (report.nan_rows) {
      std::cerr << "hipode-fidelity: " << in_file << ": " << report.nan_rows
                << " selected rows have NaN or Inf (first: row " << *report.first_nan_row
                << "); they are skipped in the figures" << std::endl;
      return 2;
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "hipode-fidelity: " << e.what() << std::endl;
    return 2;
  }
}
