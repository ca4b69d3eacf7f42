// <run_dir>/learning_curves.png, drawn by the launcher at the end of a run: every learner of the
// run on one chart (D4RL normalized score against the gradient step), read from the run folder
// each hipode-learn writes (evaluations.csv, config.json). Drawn with common/plot.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace hipode::launch {

struct LearnerCurve {
  std::string name;        // the learner's stage, e.g. learn/td3bc-hipode
  std::string algorithm;   // td3bc, iql, cql; "" if its config does not say
  std::string task;        // hopper, ...; "" if its config does not say
  bool synthetic = false;  // trained on real + synthetic data (its config names synthetic streams or files)
  double synthetic_share = 0;
  std::vector<double> steps, scores;  // its evaluations, in the order written (steps ascending)
};

// The curve of the learner whose run folder is `run_dir`: evaluations.csv's step and normalized
// columns, config.json's algo, task, synthetic_streams / synthetic_files and synthetic_share.
// nullopt when there is no evaluations.csv or no evaluation in it (a learner stopped before its
// first); a config.json missing or unreadable leaves those fields empty.
std::optional<LearnerCurve> read_learner_curve(const std::string& name, const std::string& run_dir);

// One chart of every curve: a line each in its own colour, real-only learners dashed, a legend
// naming each learner with its algorithm and data. Throws std::invalid_argument when there is no
// curve, std::runtime_error naming the path when it cannot be written.
void draw_learning_curves(const std::string& path, const std::string& title, const std::vector<LearnerCurve>& curves,
                          int width = 960, int height = 600);

// A learner's legend entry: "learn/td3bc-hipode (td3bc, real + synthetic, share 0.1)".
std::string legend_name(const LearnerCurve& curve);

}  // namespace hipode::launch
