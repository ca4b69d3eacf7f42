// Fidelity of transitions (s, a, r, s', terminal) against the true simulator: each row's state is
// set from s, a is applied for the task's frame skip, and the file's s', r and terminal are compared
// with what the task really does. Real data measures about 0 (only its float32 storage differs);
// synthetic data measures how far the models that made it are from the physics.
//
// The tasks' dynamics do not depend on the root x position, which observations drop, so the state
// of s is qpos = [0, s[0 : nq-1]], qvel = s[nq-1 :]. Where the task clips velocities in the
// observation (hopper, walker2d: +-10), an s with a velocity at the clip cannot be restored exactly:
// such rows are measured apart ("clipped"), the others ("restorable") are the headline figures.
// Target hipode_fidelity; include "fidelity/fidelity.hpp". augmenters/README.md, "Fidelity".
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/dataset.hpp"
#include "tasks/task.hpp"

namespace hipode::fidelity {

// The file's terminal flags against the task's health rule applied to some next state.
struct TerminalCounts {
  std::size_t rule_terminals = 0;    // rows the rule calls terminal
  std::size_t false_terminals = 0;   // the file says terminal, the rule says healthy
  std::size_t missed_terminals = 0;  // the rule says terminal, the file does not
};

// Figures over one set of rows. State errors are |s'_file - s'_true| / std per dimension; a row's
// error is the mean of its dimensions'. NaN where there are no rows.
struct RowFigures {
  std::size_t rows = 0;
  double state_error_median = 0;                   // median over rows of the row error
  double state_error_mean = 0;
  double state_error_p90 = 0;                      // 90th percentile of the row error
  double state_error_fraction_over_0_1 = 0;        // rows whose error exceeds 0.1 std
  std::vector<double> state_error_median_per_dim;  // (obs) median over rows of each dimension's error
  double reward_mean_abs_error = 0;                // |r_file - r_true|, r_true the task's reward rule
  double reward_mean_signed_error = 0;             // r_file - r_true: > 0 the file is optimistic
  double reward_true_mean = 0;                     // of the file's (s, a) in the simulator
  double reward_file_mean = 0;
  std::size_t file_terminals = 0;
  // What the transitions look like, beside how right they are: how far a row moves, |s' - s| / std
  // (row mean over dimensions, averaged), by the file and by the simulator from the same (s, a);
  // and how hard it pushes, |a| and the share of action entries within 5% of their bound.
  double step_file_mean = 0;
  double step_true_mean = 0;
  double action_mean_abs = 0;
  double action_saturated_fraction = 0;
  TerminalCounts rule_on_true_next;  // the simulator's s'_true: is the flag right?
  TerminalCounts rule_on_file_next;  // the file's own s': is the flag consistent with its state?
  nlohmann::json to_json() const;
};

struct FidelityReport {
  std::string task;
  std::size_t rows_in_file = 0;
  std::size_t rows_selected = 0;  // max_rows evenly spaced rows, or all
  std::size_t rows_measured = 0;  // selected rows that are neither non-finite nor unstable
  std::size_t nan_rows = 0;       // selected rows with NaN/Inf in s, a, r or s': skipped
  std::optional<std::size_t> first_nan_row;
  // Selected rows whose s MuJoCo found unstable (it resets the state, so s'_true is meaningless): skipped.
  std::size_t unstable_rows = 0;
  std::optional<std::size_t> first_unstable_row;
  std::string std_source;      // "reference" (given) or "file" (the transitions' own observations)
  std::vector<float> obs_std;  // (obs) the per-dimension std the state errors are divided by
  RowFigures restorable;       // rows whose s restores the simulator state exactly: the headline
  RowFigures clipped;          // rows whose s has a velocity at the observation clip
  double seconds = 0;
  nlohmann::json to_json() const;
};

// Measures `transitions` (obs and act dims of the task, else std::invalid_argument naming both)
// against the task. reference_obs_std (obs): the real dataset's observation std; empty: the
// transitions' own (observation_std). max_rows 0: every row; else that many evenly spaced rows
// (evenly_spaced_rows), so a 1M-row file takes seconds, not a minute or two.
FidelityReport measure_fidelity(const std::shared_ptr<const tasks::Task>& task, const data::Dataset& transitions,
                                std::span<const float> reference_obs_std, std::size_t max_rows);

// Population std of each observation dimension over the rows whose observation is finite (so a
// NaN row does not poison it), floored at 1e-3: a constant dimension would otherwise divide by 0.
std::vector<float> observation_std(const data::Dataset& dataset);

// min(rows, max_rows) row indices k * rows / max_rows, deterministic and spread over the whole
// file (episodes' starts and ends alike); every row when max_rows is 0 or at least rows.
std::vector<std::size_t> evenly_spaced_rows(std::size_t rows, std::size_t max_rows);

}  // namespace hipode::fidelity
