// An experiment's report, from its committed records alone (results/<name>/): per dataset and
// learner the scores of every condition over seeds (last, mean of the last 5 evaluations, best),
// the paired difference of each augmented condition to real only (same seed) with a bootstrap
// CI and a paired t-test, Holm-corrected over datasets, HIPODE against NoV the same way, rliable's
// aggregates over datasets (IQM with stratified bootstrap CI, probability of improvement), the
// synthetic data's fidelity against the simulator, learning curves with bands and forest plots.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "experiment.hpp"

namespace hipode::experiment {

struct ReportOptions {
  fs::path out_dir;          // report.md and plots/ (default: the experiment's results folder)
  int resamples = 10000;     // bootstrap resamples (seeded: the same records give the same report)
  double confidence = 0.95;
  std::string primary = "last_k_mean";  // the summary the tests and aggregates use; decided before any result
};

// Writes out_dir/report.md and out_dir/plots/*.png; returns the report's path. Jobs without a
// record are left out (and counted); a record that does not parse is an ExperimentError.
fs::path write_report(const Experiment& experiment, const std::vector<Job>& jobs, const ReportOptions& options);

}  // namespace hipode::experiment
