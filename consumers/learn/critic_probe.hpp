// How a trained TD3+BC critic values the rows of datasets: the critic of a hipode-learn run folder
// (config.json, checkpoint.ckpt) on rows of D4RL files, to see what synthetic data did to a
// learner's values (docs/evidence.md; deploy/experiments/critic-values.py runs it over an
// experiment's runs). hipode-critic-probe only parses and prints this.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hipode::learn {

struct CriticProbeOptions {
  std::vector<std::string> files;  // D4RL files; empty: the run's real file and synthetic files
  std::size_t max_rows = 100000;   // rows per file, evenly spaced (all if the file has fewer)
  // Rows of the first file whose state is also rolled out in the task under the run's actor: the
  // discounted true return G (the run's discount) beside Q1(s, pi(s)), which estimates it. 0: none.
  std::size_t true_states = 0;
  int horizon = 1000;              // steps of each rollout (0.99^1000: what is cut off is 4e-5 of G)
};

// Q1(s, pi(s)) against the true return from the same states: the critic's error of its own policy's
// value (positive: overestimation). Two returns: of the actor as it acts, and of the actor with
// TD3's target smoothing noise from the second step on, which is what the critic's targets value
// (r + gamma Q(s', pi(s') + clip(noise))): the second error is the critic's own, the first adds
// what the noise costs.
struct CriticTruth {
  std::string file;
  std::size_t states = 0;          // rolled out (unstable ones left out)
  std::size_t unstable = 0;        // MuJoCo found the state unstable
  double discount = 0;
  int horizon = 0;
  double q_policy_action = 0;      // mean Q1(s, pi(s)) over those states
  double true_return = 0;          // mean G of the actor
  double error = 0;                // mean (Q1 - G)
  double error_standard_error = 0; // of that mean
  double smoothed_return = 0;      // mean G of the actor with the target smoothing noise
  double smoothed_error = 0;       // mean (Q1 - that G)
  double smoothed_error_standard_error = 0;
};

struct CriticProbeFile {
  std::string file;
  std::size_t rows = 0;            // rows probed
  double q_data_action = 0;        // mean Q1(s, a) over the rows, a the file's action
  double q_policy_action = 0;      // mean Q1(s, pi(s)), pi the run's actor
};

struct CriticProbeReport {
  std::string run_dir, algo, task;
  std::int64_t step = 0;           // the checkpoint's step (the run's steps once it finished)
  std::int64_t steps = 0;          // the run's planned steps
  std::vector<CriticProbeFile> files;
  std::optional<CriticTruth> truth;  // with options.true_states > 0
  nlohmann::json to_json() const;
};

// Throws std::runtime_error naming the file and what is wrong (not a TD3+BC run folder, no
// checkpoint, a file of other dimensions).
CriticProbeReport probe_critic(const std::filesystem::path& run_dir, const CriticProbeOptions& options);

}  // namespace hipode::learn
