#include "dashboard/run_folder.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <vector>

namespace hipode::dashboard {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr size_t kMaxFiles = 20000;  // a folder this big is not a run: stop looking
constexpr uintmax_t kMaxFileBytes = 64u << 20;

struct Run {
  std::string seed;                            // which run of the group
  std::vector<std::pair<double, double>> curve;  // (step, score)
};

struct Group {
  std::string panel, line;  // the chart it is drawn on (an experiment's dataset and learner) and its line
  bool augmented = false;
  std::vector<Run> runs;
};

std::optional<json> read_json_file(const fs::path& path, std::vector<std::string>& notes) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec || size > kMaxFileBytes) {
    notes.push_back(path.string() + ": " + (ec ? ec.message() : "larger than 64 MiB") + "; left out");
    return std::nullopt;
  }
  std::ifstream in(path);
  json j = json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    notes.push_back(path.string() + ": not a JSON object (corrupt or truncated); left out");
    return std::nullopt;
  }
  return j;
}

// [{step, score}, ...] -> (step, score) pairs, skipping entries without both numbers.
std::vector<std::pair<double, double>> curve_of(const json& evaluations) {
  std::vector<std::pair<double, double>> curve;
  if (!evaluations.is_array()) return curve;
  for (const auto& e : evaluations) {
    if (!e.is_object() || !e.contains("step") || !e.contains("score")) continue;
    if (!e["step"].is_number() || !e["score"].is_number()) continue;
    const double step = e["step"].get<double>(), score = e["score"].get<double>();
    if (std::isfinite(step) && std::isfinite(score)) curve.emplace_back(step, score);
  }
  std::sort(curve.begin(), curve.end());
  return curve;
}

// Fields of files someone else wrote: the wrong type is the default, not an exception.
std::string text(const json& j, const char* key, const std::string& otherwise) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : otherwise;
}
double figure(const json& j, const char* key, double otherwise) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : otherwise;
}

bool augmented_condition(const std::string& condition) { return !condition.empty() && condition != "real"; }

json group_json(const std::string& label, const Group& g) {
  std::map<double, std::vector<double>> at;  // step -> the runs' scores there
  for (const Run& r : g.runs)
    for (const auto& [step, score] : r.curve) at[step].push_back(score);
  json mean = json::array(), band = json::array();
  for (const auto& [step, scores] : at) {
    double m = 0;
    for (double s : scores) m += s;
    m /= double(scores.size());
    double var = 0;
    for (double s : scores) var += (s - m) * (s - m);
    const double sd = scores.size() > 1 ? std::sqrt(var / double(scores.size() - 1)) : 0;
    mean.push_back({step, m});
    band.push_back({step, m - sd, m + sd});
  }
  // Last: each run's last evaluation; best: each run's best; then over the runs.
  std::vector<double> lasts, bests;
  double steps = 0;
  json runs = json::array();
  for (const Run& r : g.runs) {
    if (r.curve.empty()) continue;
    lasts.push_back(r.curve.back().second);
    double best = r.curve.front().second;
    for (const auto& p : r.curve) best = std::max(best, p.second);
    bests.push_back(best);
    steps = std::max(steps, r.curve.back().first);
    runs.push_back({{"seed", r.seed}, {"last", r.curve.back().second}, {"best", best}});
  }
  auto mean_of = [](const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m += x;
    return v.empty() ? std::nan("") : m / double(v.size());
  };
  const double last_mean = mean_of(lasts);
  double var = 0;
  for (double x : lasts) var += (x - last_mean) * (x - last_mean);
  const double last_std = lasts.size() > 1 ? std::sqrt(var / double(lasts.size() - 1)) : 0;
  auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"label", label},
          {"panel", g.panel},
          {"line", g.line},
          {"augmented", g.augmented},
          {"seeds", lasts.size()},
          {"steps", steps},
          {"mean", mean},
          {"band", band},
          {"last_mean", number(last_mean)},
          {"last_std", number(last_std)},
          {"best_mean", number(mean_of(bests))},
          {"runs", runs}};
}

}  // namespace

json load_run_folder(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw std::runtime_error("--run " + dir + ": not a folder (give a hipode-launch run folder or an experiment's results)");
  std::vector<std::string> notes;
  std::map<std::string, Group> groups;
  json components = json::array();
  size_t files = 0, summaries = 0, records = 0;
  std::vector<fs::path> paths;
  for (auto it = fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (++files > kMaxFiles) {
      notes.push_back(std::string("stopped looking after ") + std::to_string(kMaxFiles) + " files");
      break;
    }
    if (it->is_regular_file(ec) && it->path().extension() == ".json") paths.push_back(it->path());
  }
  std::sort(paths.begin(), paths.end());  // the same folder always gives the same page
  for (const fs::path& path : paths) {
    const std::string name = path.filename().string();
    if (name == "summary.json") {
      const auto j = read_json_file(path, notes);
      if (!j || !j->contains("stages") || !(*j)["stages"].is_array()) continue;
      ++summaries;
      const std::string run = fs::relative(path.parent_path(), dir, ec).string();
      for (const auto& stage : (*j)["stages"]) {
        if (!stage.is_object()) continue;
        const std::string stage_name = text(stage, "name", "?");
        const json result = stage.contains("result") && stage["result"].is_object() ? stage["result"] : json::object();
        if (summaries == 1)
          components.push_back({{"name", stage_name},
                                {"role", text(stage, "role", "")},
                                {"vendor", text(stage, "vendor", "")},
                                {"state", figure(stage, "exit_code", 1) == 0 ? "done" : "failed"},
                                {"detail", text(stage, "state", "")},
                                {"reads", json::array()},
                                {"writes", json::array()},
                                {"metrics", json::object()}});
        if (!result.contains("evaluations")) continue;
        Group& g = groups[stage_name];
        g.line = stage_name;
        g.augmented = g.augmented || figure(result, "synthetic_received", 0) > 0;
        g.runs.push_back({run.empty() || run == "." ? "run" : run, curve_of(result["evaluations"])});
      }
    } else if (name.size() > 5) {
      // hipode-experiment's learner records: {kind: learn, dataset, learner, condition, seed, evaluations}.
      const auto j = read_json_file(path, notes);
      if (!j || text(*j, "kind", "") != "learn" || !j->contains("evaluations")) continue;
      ++records;
      const std::string condition = text(*j, "condition", "?");
      const std::string label = text(*j, "dataset", "?") + " " + text(*j, "learner", "?") + " " + condition;
      Group& g = groups[label];
      g.panel = text(*j, "dataset", "?") + " · " + text(*j, "learner", "?");
      g.line = condition;
      g.augmented = augmented_condition(condition);
      g.runs.push_back({std::string("s") + std::to_string(int64_t(figure(*j, "seed", 0))), curve_of((*j)["evaluations"])});
    }
  }
  if (summaries == 0 && records == 0)
    throw std::runtime_error("--run " + dir + ": no run in it (looked for hipode-launch's summary.json and " +
                             "hipode-experiment's learner records, *.json with \"kind\": \"learn\")");
  json out{{"mode", "run"},
           {"title", fs::path(dir).filename().string().empty() ? dir : fs::path(dir).filename().string()},
           {"source", dir},
           {"kind", records ? "experiment results" : "pipeline runs"},
           {"runs", summaries + records},
           {"components", summaries == 1 ? components : json::array()},
           {"notes", notes},
           {"version", 1}};
  out["groups"] = json::array();
  for (const auto& [label, g] : groups) out["groups"].push_back(group_json(label, g));
  return out;
}

}  // namespace hipode::dashboard
