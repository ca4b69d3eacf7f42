#include "experiment.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <sstream>

namespace hipode::experiment {

namespace {

[[noreturn]] void fail(const fs::path& file, const std::string& what) {
  throw ExperimentError(file.string() + ": " + what);
}

template <class T>
T read_scalar(const fs::path& file, const YAML::Node& node, const std::string& key) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    fail(file, "'" + key + "' is not a valid value (" + YAML::Dump(node) + ")");
  }
}

std::vector<std::string> read_strings(const fs::path& file, const YAML::Node& node, const std::string& key) {
  std::vector<std::string> out;
  if (!node) return out;
  if (!node.IsSequence()) fail(file, "'" + key + "' must be a list");
  for (const auto& n : node) out.push_back(read_scalar<std::string>(file, n, key));
  return out;
}

std::vector<std::uint64_t> read_seeds(const fs::path& file, const YAML::Node& node, const std::string& key) {
  if (!node || !node.IsSequence() || node.size() == 0) fail(file, "'" + key + "' must be a non-empty list of seeds");
  std::vector<std::uint64_t> out;
  std::set<std::uint64_t> seen;
  for (const auto& n : node) {
    out.push_back(read_scalar<std::uint64_t>(file, n, key));
    if (!seen.insert(out.back()).second) fail(file, "'" + key + "' names seed " + std::to_string(out.back()) + " twice");
  }
  return out;
}

// A dataset name is "<task>-<kind>" of a recipe in deploy/datasets/<task>.yaml.
std::pair<std::string, std::string> split_dataset(const std::string& dataset) {
  const auto dash = dataset.find('-');
  return {dataset.substr(0, dash), dash == std::string::npos ? "" : dataset.substr(dash + 1)};
}

// Shortest text that reads back as the same double ("0.1", not "0.100000").
std::string fmt_number(double v) {
  char buffer[32];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, v);
    if (std::strtod(buffer, nullptr) == v) break;
  }
  return buffer;
}

std::string seed_tag(char letter, std::uint64_t seed) { return std::string(1, letter) + std::to_string(seed); }

}  // namespace

const Condition& Experiment::condition(const std::string& condition_name) const {
  for (const auto& c : conditions)
    if (c.name == condition_name) return c;
  throw ExperimentError("experiment " + name + " has no condition '" + condition_name + "'");
}

const LearnerSpec& Experiment::learner(const std::string& learner_name) const {
  for (const auto& l : learners)
    if (l.name == learner_name) return l;
  throw ExperimentError("experiment " + name + " has no learner '" + learner_name + "'");
}

bool Experiment::learner_runs_on(const LearnerSpec& learner, const std::string& dataset) const {
  return learner.datasets.empty() ||
         std::find(learner.datasets.begin(), learner.datasets.end(), dataset) != learner.datasets.end();
}

fs::path Experiment::dataset_file(const std::string& dataset) const {
  std::ostringstream scale;
  scale << dataset_scale;  // hipode-make-datasets writes <task>-<kind>[-x<scale>].hdf5, the scale as ostream prints it
  return data_dir / (dataset + (dataset_scale == 1 ? "" : "-x" + scale.str()) + ".hdf5");
}

double Experiment::synthetic_amount_taken_from(const std::string& file_condition) const {
  double most = 0;
  for (const auto& c : conditions)
    if (c.augmented && c.file_condition() == file_condition) most = std::max(most, synthetic_amount_of(c));
  return most;
}

bool MoreSeeds::runs(const std::string& condition) const {
  return std::find(conditions.begin(), conditions.end(), condition) != conditions.end();
}

bool Experiment::is_more_seed(std::uint64_t seed) const {
  return more_seeds && std::find(more_seeds->seeds.begin(), more_seeds->seeds.end(), seed) != more_seeds->seeds.end();
}

std::uint64_t Experiment::augment_seed_for(std::uint64_t learner_seed, std::size_t seed_index) const {
  if (is_more_seed(learner_seed) && !more_seeds->augment_seeds.empty())
    return more_seeds->augment_seeds[(seed_index - seeds.size()) % more_seeds->augment_seeds.size()];
  return augment_seeds[seed_index % augment_seeds.size()];
}

namespace {

Experiment read_experiment(const fs::path& path, const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::Exception& e) {
    fail(path, std::string("not a readable YAML file: ") + e.what());
  }
  if (!root.IsMap()) fail(path, "not a YAML mapping");
  for (const auto& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos) throw ExperimentError("--set " + o + ": expected key=value");
    const std::string key = o.substr(0, eq), value = o.substr(eq + 1);
    if (key == "name") {
      root["name"] = value;
    } else if (key.rfind("budget.", 0) == 0) {
      root["budget"][key.substr(7)] = YAML::Load(value);
    } else if (key == "seeds" || key == "augment_seeds" || key == "datasets" || key == "dataset_scale" ||
               key == "data_dir" || key == "work_dir" || key == "results_dir") {
      root[key] = YAML::Load(value);
    } else {
      throw ExperimentError("--set " + o + ": only name, seeds, augment_seeds, datasets, dataset_scale, data_dir, "
                            "work_dir, results_dir and budget.<key> can be set");
    }
  }
  static const std::set<std::string> known{"name",   "datasets",      "conditions", "learners",    "seeds",
                                           "augment_seeds", "budget", "goal", "more_seeds", "dataset_scale",
                                           "data_dir", "work_dir", "results_dir", "holm_family", "order"};
  for (const auto& kv : root)
    if (!known.count(kv.first.as<std::string>())) fail(path, "unknown key '" + kv.first.as<std::string>() + "'");

  Experiment e;
  e.description = path;
  if (!root["name"]) fail(path, "'name' is missing");
  e.name = read_scalar<std::string>(path, root["name"], "name");
  if (e.name.empty() || e.name.find('/') != std::string::npos) fail(path, "'name' must be a plain non-empty name");
  e.datasets = read_strings(path, root["datasets"], "datasets");
  if (e.datasets.empty()) fail(path, "'datasets' must list at least one dataset");
  for (const auto& d : e.datasets) {
    const auto [task, kind] = split_dataset(d);
    if (task.empty() || kind.empty()) fail(path, "dataset '" + d + "' is not <task>-<kind>, e.g. hopper-medium-replay");
    if (std::count(e.datasets.begin(), e.datasets.end(), d) > 1) fail(path, "dataset '" + d + "' is listed twice");
  }

  const YAML::Node conditions = root["conditions"];
  if (!conditions || !conditions.IsMap() || conditions.size() == 0) fail(path, "'conditions' must map names to settings");
  for (const auto& kv : conditions) {
    Condition c;
    c.name = kv.first.as<std::string>();
    const YAML::Node body = kv.second;
    if (!body.IsMap() && !body.IsNull()) fail(path, "condition '" + c.name + "' must be a mapping ({} for real only)");
    if (body.IsMap()) {
      const std::string where = "conditions." + c.name + ".";
      for (const auto& field : body) {
        const auto key = field.first.as<std::string>();
        if (key == "augment") c.augment_args = read_strings(path, field.second, where + key);
        else if (key == "synthetic_from") c.synthetic_from = read_scalar<std::string>(path, field.second, where + key);
        else if (key == "synthetic_share") c.synthetic_share = read_scalar<double>(path, field.second, where + key);
        else if (key == "synthetic_amount") c.synthetic_amount = read_scalar<double>(path, field.second, where + key);
        else if (key == "augment_steps") c.augment_steps = read_scalar<std::int64_t>(path, field.second, where + key);
        else fail(path, "condition '" + c.name + "': unknown key '" + key + "'");
      }
      if (body["augment"] && body["synthetic_from"])
        fail(path, "condition '" + c.name + "': 'augment' makes a file of its own, 'synthetic_from' reads another's: "
                   "one of the two");
      c.augmented = body["augment"] || body["synthetic_from"];
      if (!c.augmented && (c.synthetic_share || c.synthetic_amount || c.augment_steps))
        fail(path, "condition '" + c.name + "': synthetic_share, synthetic_amount and augment_steps need synthetic "
                   "data ('augment' or 'synthetic_from')");
      if (c.augment_steps && !body["augment"])
        fail(path, "condition '" + c.name + "': augment_steps needs 'augment' (a file of its own)");
    }
    e.conditions.push_back(std::move(c));
  }
  for (const auto& c : e.conditions) {
    if (c.synthetic_from.empty()) continue;
    const auto source = std::find_if(e.conditions.begin(), e.conditions.end(),
                                     [&](const Condition& x) { return x.name == c.synthetic_from; });
    if (source == e.conditions.end() || !source->makes_file())
      fail(path, "condition '" + c.name + "': synthetic_from '" + c.synthetic_from +
                     "' is not a condition with 'augment' (one that makes a file)");
  }

  const YAML::Node learners = root["learners"];
  if (!learners || !learners.IsMap() || learners.size() == 0) fail(path, "'learners' must map names to settings");
  for (const auto& kv : learners) {
    LearnerSpec l;
    l.name = kv.first.as<std::string>();
    const YAML::Node body = kv.second;
    if (!body.IsMap() || !body["algo"]) fail(path, "learner '" + l.name + "' needs 'algo' (td3bc, iql or cql)");
    for (const auto& field : body) {
      const auto key = field.first.as<std::string>();
      if (key != "algo" && key != "args" && key != "datasets")
        fail(path, "learner '" + l.name + "': unknown key '" + key + "'");
    }
    l.algo = read_scalar<std::string>(path, body["algo"], "learners." + l.name + ".algo");
    if (l.algo != "td3bc" && l.algo != "iql" && l.algo != "cql")
      fail(path, "learner '" + l.name + "': algo '" + l.algo + "' is not td3bc, iql or cql");
    l.args = read_strings(path, body["args"], "learners." + l.name + ".args");
    l.datasets = read_strings(path, body["datasets"], "learners." + l.name + ".datasets");
    for (const auto& d : l.datasets)
      if (std::find(e.datasets.begin(), e.datasets.end(), d) == e.datasets.end())
        fail(path, "learner '" + l.name + "' names dataset '" + d + "', which 'datasets' does not list");
    e.learners.push_back(std::move(l));
  }

  e.seeds = read_seeds(path, root["seeds"], "seeds");
  e.augment_seeds = root["augment_seeds"] ? read_seeds(path, root["augment_seeds"], "augment_seeds")
                                          : std::vector<std::uint64_t>{0};
  if (const YAML::Node b = root["budget"]) {
    if (!b.IsMap()) fail(path, "'budget' must be a mapping");
    for (const auto& kv : b) {
      const auto key = kv.first.as<std::string>();
      const std::string where = "budget." + key;
      if (key == "learn_steps") e.budget.learn_steps = read_scalar<std::int64_t>(path, kv.second, where);
      else if (key == "eval_every") e.budget.eval_every = read_scalar<std::int64_t>(path, kv.second, where);
      else if (key == "eval_episodes") e.budget.eval_episodes = read_scalar<int>(path, kv.second, where);
      else if (key == "synthetic_share") e.budget.synthetic_share = read_scalar<double>(path, kv.second, where);
      else if (key == "synthetic_amount") e.budget.synthetic_amount = read_scalar<double>(path, kv.second, where);
      else if (key == "augment_steps") e.budget.augment_steps = read_scalar<std::int64_t>(path, kv.second, where);
      else fail(path, "unknown key '" + where + "'");
    }
  }
  const Budget& b = e.budget;
  if (b.learn_steps < 1 || b.eval_every < 1 || b.eval_episodes < 1 || b.augment_steps < 1)
    fail(path, "budget: steps, eval_every, eval_episodes and augment_steps must be positive");
  if (!(b.synthetic_share > 0 && b.synthetic_share < 1)) fail(path, "budget.synthetic_share must lie in (0, 1)");
  if (!(b.synthetic_amount > 0)) fail(path, "budget.synthetic_amount must be positive");
  for (const auto& c : e.conditions) {
    const std::string where = "conditions." + c.name + ".";
    if (c.augment_steps && *c.augment_steps < 1) fail(path, where + "augment_steps must be positive");
    if (c.synthetic_share && !(*c.synthetic_share > 0 && *c.synthetic_share < 1))
      fail(path, where + "synthetic_share must lie in (0, 1)");
    if (c.synthetic_amount && !(*c.synthetic_amount > 0)) fail(path, where + "synthetic_amount must be positive");
  }
  if (const YAML::Node g = root["goal"]) {
    if (!g.IsMap()) fail(path, "'goal' must be a mapping");
    Goal goal;
    for (const auto& kv : g) {
      const auto key = kv.first.as<std::string>();
      const std::string where = "goal." + key;
      if (key == "treatment") goal.treatment = read_scalar<std::string>(path, kv.second, where);
      else if (key == "control") goal.control = read_scalar<std::string>(path, kv.second, where);
      else if (key == "mean_gain") goal.mean_gain = read_scalar<double>(path, kv.second, where);
      else if (key == "ci_above_zero") goal.ci_above_zero = read_scalar<double>(path, kv.second, where);
      else if (key == "no_significant_loss") goal.no_significant_loss = read_scalar<bool>(path, kv.second, where);
      else if (key == "above") goal.above = read_strings(path, kv.second, where);
      else fail(path, "unknown key '" + where + "'");
    }
    auto is_condition = [&](const std::string& c) {
      return std::any_of(e.conditions.begin(), e.conditions.end(), [&](const Condition& x) { return x.name == c; });
    };
    if (!is_condition(goal.treatment) || !is_condition(goal.control) || goal.treatment == goal.control)
      fail(path, "goal: 'treatment' and 'control' must name two of the conditions");
    for (const auto& c : goal.above)
      if (!is_condition(c) || c == goal.treatment)
        fail(path, "goal.above: '" + c + "' is not a condition other than the treatment");
    if (!std::isfinite(goal.mean_gain)) fail(path, "goal.mean_gain must be a number");
    if (!(goal.ci_above_zero >= 0 && goal.ci_above_zero <= 1)) fail(path, "goal.ci_above_zero must lie in [0, 1]");
    e.goal = goal;
  }
  if (const YAML::Node m = root["more_seeds"]) {
    if (!m.IsMap()) fail(path, "'more_seeds' must be a mapping of 'seeds' and 'cells'");
    for (const auto& kv : m) {
      const auto key = kv.first.as<std::string>();
      if (key != "seeds" && key != "cells" && key != "augment_seeds" && key != "conditions")
        fail(path, "unknown key 'more_seeds." + key + "'");
    }
    MoreSeeds more;
    more.seeds = read_seeds(path, m["seeds"], "more_seeds.seeds");
    if (m["augment_seeds"]) more.augment_seeds = read_seeds(path, m["augment_seeds"], "more_seeds.augment_seeds");
    for (const auto s : more.seeds)
      if (std::find(e.seeds.begin(), e.seeds.end(), s) != e.seeds.end())
        fail(path, "more_seeds.seeds: seed " + std::to_string(s) + " is already one of 'seeds'");
    const YAML::Node cells = m["cells"];
    if (!cells || !cells.IsSequence() || cells.size() == 0)
      fail(path, "'more_seeds.cells' must list at least one {learner: L, dataset: D}");
    for (const auto& cell : cells) {
      if (!cell.IsMap() || !cell["learner"] || !cell["dataset"] || cell.size() != 2)
        fail(path, "more_seeds.cells: each entry is {learner: L, dataset: D}, not " + YAML::Dump(cell));
      const auto learner = read_scalar<std::string>(path, cell["learner"], "more_seeds.cells.learner");
      const auto dataset = read_scalar<std::string>(path, cell["dataset"], "more_seeds.cells.dataset");
      const auto l = std::find_if(e.learners.begin(), e.learners.end(),
                                  [&](const LearnerSpec& x) { return x.name == learner; });
      if (l == e.learners.end()) fail(path, "more_seeds.cells: no learner '" + learner + "'");
      if (std::find(e.datasets.begin(), e.datasets.end(), dataset) == e.datasets.end() ||
          !e.learner_runs_on(*l, dataset))
        fail(path, "more_seeds.cells: learner '" + learner + "' does not run on dataset '" + dataset + "'");
      if (std::find(more.cells.begin(), more.cells.end(), std::make_pair(learner, dataset)) != more.cells.end())
        fail(path, "more_seeds.cells: " + learner + " on " + dataset + " is listed twice");
      more.cells.emplace_back(learner, dataset);
    }
    if (const YAML::Node listed = m["conditions"]) {
      if (!listed.IsSequence() || listed.size() == 0)
        fail(path, "'more_seeds.conditions' must list at least one of the conditions");
      std::set<std::string> names;
      for (const auto& item : listed) {
        const auto name = read_scalar<std::string>(path, item, "more_seeds.conditions");
        if (std::none_of(e.conditions.begin(), e.conditions.end(), [&](const Condition& c) { return c.name == name; }))
          fail(path, "more_seeds.conditions: no condition '" + name + "'");
        if (!names.insert(name).second) fail(path, "more_seeds.conditions: '" + name + "' is listed twice");
      }
      for (const auto& c : e.conditions)  // the description's order, whatever the list's
        if (names.count(c.name)) more.conditions.push_back(c.name);
      if (e.goal)
        for (const auto& name : {e.goal->treatment, e.goal->control})
          if (!names.count(name))
            fail(path, "more_seeds.conditions: the goal's '" + name + "' is missing (the rule for more seeds compares " +
                           e.goal->treatment + " with " + e.goal->control + ")");
    } else {
      for (const auto& c : e.conditions) more.conditions.push_back(c.name);
    }
    e.more_seeds = std::move(more);
  }
  if (root["holm_family"]) {
    const auto family = read_scalar<std::string>(path, root["holm_family"], "holm_family");
    if (family != "datasets" && family != "contrasts")
      fail(path, "holm_family: '" + family + "' is not datasets (each learner and contrast over its datasets) or "
                 "contrasts (each learner over all its contrasts and datasets)");
    e.holm_over_contrasts = family == "contrasts";
  }
  if (root["order"]) {
    const auto order = read_scalar<std::string>(path, root["order"], "order");
    if (order != "seeds" && order != "conditions")
      fail(path, "order: '" + order + "' is not seeds (every condition of a seed, seed by seed) or conditions "
                 "(every seed of a condition, condition by condition)");
    e.condition_major = order == "conditions";
  }
  if (root["dataset_scale"]) {
    e.dataset_scale = read_scalar<double>(path, root["dataset_scale"], "dataset_scale");
    if (!(e.dataset_scale > 0)) fail(path, "'dataset_scale' must be positive");
  }
  auto folder = [&](const char* key, fs::path fallback) {
    return root[key] ? fs::path(read_scalar<std::string>(path, root[key], key)) : fallback;
  };
  e.data_dir = folder("data_dir", "data");
  e.work_dir = folder("work_dir", "work") / e.name;
  e.results_dir = folder("results_dir", "results") / e.name;
  return e;
}

}  // namespace

Experiment load_experiment(const fs::path& path, const std::vector<std::string>& overrides) {
  try {
    return read_experiment(path, overrides);
  } catch (const YAML::Exception& e) {
    // A value of the wrong shape anywhere (a map as a key, a list where a name belongs): named.
    fail(path, e.what());
  }
}

const char* to_string(JobKind kind) {
  switch (kind) {
    case JobKind::kDataset: return "dataset";
    case JobKind::kAugment: return "augment";
    case JobKind::kLearn: return "learn";
  }
  return "?";
}

std::vector<Job> plan(const Experiment& e, const fs::path& bin_dir) {
  std::vector<Job> jobs;
  auto exe = [&](const char* name) { return (bin_dir / name).string(); };
  // One learner run; `seed_index` counts the seeds in order, `seeds` first, then `more_seeds`.
  auto learn_job = [&](const std::string& dataset, const LearnerSpec& l, const Condition& c, std::uint64_t seed,
                       std::size_t seed_index) {
    const fs::path real_file = e.dataset_file(dataset);
    Job learn;
    learn.kind = JobKind::kLearn;
    learn.dataset = dataset;
    learn.condition = c.name;
    learn.learner = l.name;
    learn.algo = l.algo;
    learn.seed = seed;
    learn.more_seed = e.is_more_seed(seed);
    learn.id = "learn/" + dataset + "/" + l.name + "/" + c.name + "/" + seed_tag('s', seed);
    learn.run_dir = e.work_dir / "runs" / dataset / l.name / c.name / seed_tag('s', seed);
    learn.record = e.results_dir / dataset / l.name / c.name / (seed_tag('s', seed) + ".json");
    learn.needs = {"dataset/" + dataset};
    std::vector<std::string> argv{exe("hipode-learn"), "--algo", l.algo, "--name",
                                  "experiment/" + e.name + "/" + learn.id, "--real-file", real_file.string(),
                                  "--steps", std::to_string(e.budget.learn_steps), "--eval-every",
                                  std::to_string(e.budget.eval_every), "--eval-episodes",
                                  std::to_string(e.budget.eval_episodes), "--seed", std::to_string(seed),
                                  "--run-dir", learn.run_dir.string(), "--progress-every", "60", "--json"};
    if (c.augmented) {
      learn.augment_seed = e.augment_seed_for(seed, seed_index);
      const std::string file = c.file_condition() + "-" + seed_tag('a', learn.augment_seed);
      learn.needs.push_back("augment/" + dataset + "/" + c.file_condition() + "/" + seed_tag('a', learn.augment_seed));
      const fs::path synthetic = e.work_dir / "synthetic" / dataset / (file + ".hdf5");
      argv.insert(argv.end(), {"--synthetic-file", synthetic.string(), "--synthetic-share",
                               fmt_number(e.synthetic_share_of(c)), "--synthetic-amount",
                               fmt_number(e.synthetic_amount_of(c))});
    }
    argv.insert(argv.end(), l.args.begin(), l.args.end());
    learn.commands.push_back({argv, learn.run_dir / "learn.out", learn.run_dir / "learn.err"});
    return learn;
  };
  // One synthetic file: the condition's augmenter with seed a on the dataset.
  auto augment_job = [&](const std::string& dataset, const Condition& c, std::uint64_t a) {
    const fs::path real_file = e.dataset_file(dataset);
    Job aug;
    aug.kind = JobKind::kAugment;
    aug.dataset = dataset;
    aug.condition = c.name;
    aug.seed = a;
    aug.id = "augment/" + dataset + "/" + c.name + "/" + seed_tag('a', a);
    aug.run_dir = e.work_dir / "augment" / dataset / (c.name + "-" + seed_tag('a', a));
    aug.data_file = e.work_dir / "synthetic" / dataset / (c.name + "-" + seed_tag('a', a) + ".hdf5");
    aug.record = e.results_dir / dataset / "synthetic" / (c.name + "-" + seed_tag('a', a) + ".json");
    aug.needs = {"dataset/" + dataset};
    std::vector<std::string> argv{exe("hipode-augment"), "--in", real_file.string(), "--out-file",
                                  aug.data_file.string(), "--run-dir", aug.run_dir.string(), "--train-steps",
                                  std::to_string(e.augment_steps_of(c)), "--seed", std::to_string(a), "--json"};
    argv.insert(argv.end(), c.augment_args.begin(), c.augment_args.end());
    aug.commands.push_back({argv, aug.run_dir / "augment.out", aug.run_dir / "augment.err"});
    aug.commands.push_back({{exe("hipode-fidelity"), "--in", aug.data_file.string(), "--reference",
                             real_file.string(), "--json"},
                            aug.run_dir / "fidelity.json", aug.run_dir / "fidelity.err"});
    return aug;
  };
  for (const auto& dataset : e.datasets) {
    const auto [task, kind] = split_dataset(dataset);
    const fs::path real_file = e.dataset_file(dataset);

    Job data;
    data.kind = JobKind::kDataset;
    data.id = "dataset/" + dataset;
    data.dataset = dataset;
    data.run_dir = e.work_dir / "datasets" / dataset;
    data.data_file = real_file;
    data.record = e.results_dir / dataset / "real-fidelity.json";
    std::ostringstream scale;
    scale << e.dataset_scale;
    data.commands.push_back({{exe("hipode-make-datasets"), "--task", task, "--kind", kind, "--scale", scale.str(),
                              "--out-dir", e.data_dir.string(), "--bin-dir", bin_dir.string(), "--json"},
                             data.run_dir / "make.out", data.run_dir / "make.err"});
    data.commands.push_back({{exe("hipode-fidelity"), "--in", real_file.string(), "--json"},
                             data.run_dir / "fidelity.json", data.run_dir / "fidelity.err"});
    jobs.push_back(data);

    auto files_of = [&](const Condition& c) {
      if (c.makes_file())
        for (const auto a : e.augment_seeds) jobs.push_back(augment_job(dataset, c, a));
    };
    if (e.condition_major) {
      for (const auto& c : e.conditions) {
        files_of(c);
        for (const auto& l : e.learners)
          if (e.learner_runs_on(l, dataset))
            for (std::size_t si = 0; si < e.seeds.size(); ++si)
              jobs.push_back(learn_job(dataset, l, c, e.seeds[si], si));
      }
      continue;
    }
    for (const auto& c : e.conditions) files_of(c);
    for (std::size_t si = 0; si < e.seeds.size(); ++si)
      for (const auto& l : e.learners) {
        if (!e.learner_runs_on(l, dataset)) continue;
        for (const auto& c : e.conditions) jobs.push_back(learn_job(dataset, l, c, e.seeds[si], si));
      }
  }
  if (e.more_seeds) {
    // Cell by cell: the cell's own synthetic files not planned yet (once per dataset and condition),
    // then its runs seed by seed; so a new machine remakes only the files of the cells it reaches.
    std::set<std::string> planned;
    for (const auto& j : jobs) planned.insert(j.id);
    for (const auto& cell : e.more_seeds->cells) {
      const std::string& dataset = cell.second;
      for (const auto& c : e.conditions) {
        // A file of its own for each condition that makes one and that a condition they run reads.
        const bool read = std::any_of(e.conditions.begin(), e.conditions.end(), [&](const Condition& x) {
          return x.augmented && e.more_seeds->runs(x.name) && x.file_condition() == c.name;
        });
        if (!c.makes_file() || !read) continue;
        for (const auto a : e.more_seeds->augment_seeds) {
          Job aug = augment_job(dataset, c, a);
          aug.more_seed = true;
          if (planned.insert(aug.id).second) jobs.push_back(aug);
        }
      }
      for (std::size_t k = 0; k < e.more_seeds->seeds.size(); ++k)
        for (const auto& c : e.conditions)
          if (e.more_seeds->runs(c.name))
            jobs.push_back(learn_job(dataset, e.learner(cell.first), c, e.more_seeds->seeds[k], e.seeds.size() + k));
    }
  }
  return jobs;
}

}  // namespace hipode::experiment
