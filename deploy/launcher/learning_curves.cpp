#include "learning_curves.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "plot/plot.hpp"

namespace hipode::launch {

namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::istringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) cells.push_back(cell);
  return cells;
}

// What the learner's config says of its data and algorithm; fields stay empty if it cannot be read.
void read_config(const std::string& path, LearnerCurve& curve) {
  std::ifstream in(path);
  if (!in) return;
  const nlohmann::json config = nlohmann::json::parse(in, nullptr, false);
  if (!config.is_object()) return;
  if (config.contains("algo") && config["algo"].is_string()) curve.algorithm = config["algo"];
  if (config.contains("task") && config["task"].is_string()) curve.task = config["task"];
  for (const char* sources : {"synthetic_streams", "synthetic_files"})
    if (config.contains(sources) && config[sources].is_array() && !config[sources].empty()) curve.synthetic = true;
  if (config.contains("synthetic_share") && config["synthetic_share"].is_number())
    curve.synthetic_share = config["synthetic_share"];
}

}  // namespace

std::optional<LearnerCurve> read_learner_curve(const std::string& name, const std::string& run_dir) {
  std::ifstream csv(run_dir + "/evaluations.csv");
  std::string line;
  if (!csv || !std::getline(csv, line)) return std::nullopt;
  // By the header's names: the columns may grow.
  const std::vector<std::string> header = split_csv(line);
  size_t step_column = header.size(), score_column = header.size();
  for (size_t c = 0; c < header.size(); ++c) {
    if (header[c] == "step") step_column = c;
    if (header[c] == "normalized") score_column = c;
  }
  if (step_column == header.size() || score_column == header.size()) return std::nullopt;
  LearnerCurve curve;
  curve.name = name;
  while (std::getline(csv, line)) {
    const std::vector<std::string> cells = split_csv(line);
    if (cells.size() <= std::max(step_column, score_column)) continue;  // a line cut by a crash
    try {
      const double step = std::stod(cells[step_column]), score = std::stod(cells[score_column]);
      curve.steps.push_back(step);
      curve.scores.push_back(score);
    } catch (const std::exception&) {
    }
  }
  if (curve.steps.empty()) return std::nullopt;
  read_config(run_dir + "/config.json", curve);
  return curve;
}

std::string legend_name(const LearnerCurve& curve) {
  std::ostringstream data;
  if (curve.synthetic) {
    data << "real + synthetic";
    if (curve.synthetic_share > 0) data << ", share " << curve.synthetic_share;
  } else {
    data << "real only";
  }
  return curve.name + " (" + (curve.algorithm.empty() ? "" : curve.algorithm + ", ") + data.str() + ")";
}

void draw_learning_curves(const std::string& path, const std::string& title, const std::vector<LearnerCurve>& curves,
                          int width, int height) {
  if (curves.empty()) throw std::invalid_argument("draw_learning_curves: no learner's curve to draw in " + path);
  std::vector<plot::Series> series;
  for (const LearnerCurve& c : curves) series.push_back({legend_name(c), c.steps, c.scores, !c.synthetic});
  plot::line_chart(path, series, {title, "gradient step", "D4RL normalized score", width, height, false});
}

}  // namespace hipode::launch
