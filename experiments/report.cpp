#include "report.hpp"

#include <xxhash.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "plot/plot.hpp"
#include "runner.hpp"
#include "stats/statistics.hpp"

namespace hipode::experiment {

namespace {

using Json = nlohmann::json;

// The seed of a bootstrap, from what it is about: the same records give the same report.
std::uint64_t seed_of(const std::string& label) { return XXH3_64bits(label.data(), label.size()); }

std::string pm(const std::vector<double>& x) {
  if (x.empty()) return "";
  return x.size() > 1 ? fmt::format("{:.1f} ± {:.1f}", stats::mean(x), stats::sample_std(x))
                      : fmt::format("{:.1f}", x[0]);
}

// `a`, `b`: a set of commits as the report names them.
std::string code_list(const std::set<std::string>& items) {
  std::string out;
  for (const auto& i : items) out += (out.empty() ? "`" : ", `") + i + "`";
  return out;
}

std::string p_text(double p) { return p < 0.001 ? "<0.001" : fmt::format("{:.3f}", p); }

// Runs of one (dataset, learner, condition), by seed.
using Runs = std::map<std::uint64_t, Json>;
using RunsByCell = std::map<std::tuple<std::string, std::string, std::string>, Runs>;  // (dataset, learner, condition)

struct Comparison {
  std::string dataset, learner, treatment, control;
  std::vector<double> differences;  // treatment - control, by seed
  std::size_t pairs = 0;
  stats::Interval gain{0, 0, 0};      // bootstrap percentile CI of the mean difference
  stats::Interval t_interval{0, 0, 0};  // the paired t-test's interval (wider at few pairs)
  double p = 1, p_holm = 1;
  bool tested = false;  // at least 2 pairs
};

std::vector<double> metric_of(const Runs& runs, const std::string& metric) {
  std::vector<double> out;
  for (const auto& [seed, r] : runs) out.push_back(r["summary"][metric].get<double>());
  return out;
}

// A nested value by its keys, or NaN if absent.
double number_at(const Json& j, std::initializer_list<const char*> keys) {
  const Json* node = &j;
  for (const char* key : keys) {
    if (!node->is_object() || !node->contains(key)) return std::nan("");
    node = &(*node)[key];
  }
  return node->is_number() ? node->get<double>() : std::nan("");
}

std::string number_text(double v, const char* format = "{:.4f}") {
  return std::isfinite(v) ? fmt::format(fmt::runtime(format), v) : "-";
}

// How many datasets the learner is planned on: the family of its tests per contrast.
std::size_t planned_datasets(const Experiment& e, const LearnerSpec& l) {
  return std::size_t(std::count_if(e.datasets.begin(), e.datasets.end(),
                                   [&](const std::string& dataset) { return e.learner_runs_on(l, dataset); }));
}

// The paired comparisons of treatment against control for one learner, one per dataset with
// runs of both; Holm's correction over the family of `family_size` planned tests, a test not made
// yet (no runs, or fewer than 2 pairs) counting as p = 1. Until the family is whole the Holm p is
// thus an upper bound: a loss or gain it calls significant stays so whatever the other datasets give.
std::vector<Comparison> compare(const Experiment& e, const RunsByCell& runs, const LearnerSpec& l,
                                const std::string& treatment, const std::string& control, const std::string& metric,
                                const ReportOptions& options, std::size_t family_size) {
  std::vector<Comparison> out;
  std::vector<std::size_t> family;
  for (const auto& dataset : e.datasets) {
    if (!e.learner_runs_on(l, dataset)) continue;
    const auto t = runs.find({dataset, l.name, treatment}), c = runs.find({dataset, l.name, control});
    if (t == runs.end() || c == runs.end()) continue;
    std::vector<double> x, y;
    Comparison cmp;
    cmp.dataset = dataset;
    cmp.learner = l.name;
    cmp.treatment = treatment;
    cmp.control = control;
    for (const auto& [seed, r] : t->second)
      if (c->second.count(seed)) {
        x.push_back(r["summary"][metric].get<double>());
        y.push_back(c->second.at(seed)["summary"][metric].get<double>());
        cmp.differences.push_back(x.back() - y.back());
      }
    if (cmp.differences.empty()) continue;
    cmp.pairs = cmp.differences.size();
    cmp.gain = stats::bootstrap_mean_ci(cmp.differences, options.confidence, options.resamples,
                                        seed_of(dataset + l.name + treatment + control));
    if (cmp.pairs >= 2) {
      const auto test = stats::paired_t_test(x, y, options.confidence);
      cmp.p = test.p_value;
      cmp.t_interval = {test.mean_difference, test.ci_low, test.ci_high};
      cmp.tested = true;
      family.push_back(out.size());
    }
    out.push_back(std::move(cmp));
  }
  std::vector<double> ps;
  for (const auto i : family) ps.push_back(out[i].p);
  ps.resize(std::max(ps.size(), family_size), 1.0);
  const auto adjusted = stats::holm_adjust(ps);
  for (std::size_t k = 0; k < family.size(); ++k) out[family[k]].p_holm = adjusted[k];
  return out;
}

// Holm's correction again with each learner as one family: every contrast on every planned
// dataset (`planned` tests per learner), a test not made yet counting as p = 1 (holm_family:
// contrasts, for a sweep of levers on one dataset).
void holm_over_contrasts(const Experiment& e, std::vector<Comparison>& comparisons,
                         const std::function<std::size_t(const LearnerSpec&)>& planned) {
  for (const auto& l : e.learners) {
    std::vector<std::size_t> family;
    std::vector<double> ps;
    for (std::size_t i = 0; i < comparisons.size(); ++i)
      if (comparisons[i].learner == l.name && comparisons[i].tested) {
        family.push_back(i);
        ps.push_back(comparisons[i].p);
      }
    ps.resize(std::max(ps.size(), planned(l)), 1.0);
    const auto adjusted = stats::holm_adjust(ps);
    for (std::size_t k = 0; k < family.size(); ++k) comparisons[family[k]].p_holm = adjusted[k];
  }
}

// The scores of (dataset, learner), a row per condition: seeds, last, last-5, best.
void write_scores_table(std::ostringstream& md, const std::vector<Condition>& conditions, const RunsByCell& runs,
                        const std::string& dataset, const LearnerSpec& l) {
  md << "| condition | seeds | last | last-5 | best |\n|---|---:|---:|---:|---:|\n";
  for (const auto& c : conditions) {
    const auto it = runs.find({dataset, l.name, c.name});
    if (it == runs.end()) {
      md << "| " << c.name << " | 0 | | | |\n";
      continue;
    }
    md << "| " << c.name << " | " << it->second.size() << " | " << pm(metric_of(it->second, "last")) << " | "
       << pm(metric_of(it->second, "last_k_mean")) << " | " << pm(metric_of(it->second, "best")) << " |\n";
  }
  md << "\n";
}

// The primary metric of every seed of (dataset, learner): a row per condition and a column per
// seed, then a row for each augmented condition minus real only (the pairs the comparisons
// average). Seeds go across because a sweep has many more conditions than seeds.
void write_per_seed_table(std::ostringstream& md, const std::vector<Condition>& conditions, const RunsByCell& runs,
                          const std::string& dataset, const LearnerSpec& l, const std::string& metric,
                          const Condition* real) {
  std::set<std::uint64_t> seeds;
  for (const auto& c : conditions)
    if (const auto it = runs.find({dataset, l.name, c.name}); it != runs.end())
      for (const auto& [seed, r] : it->second) seeds.insert(seed);
  if (seeds.empty()) return;
  // NaN where a run is missing, so a difference with it is missing too (printed "-").
  auto value = [&](const std::string& condition, std::uint64_t seed) {
    const auto it = runs.find({dataset, l.name, condition});
    if (it == runs.end() || !it->second.count(seed)) return std::nan("");
    return it->second.at(seed)["summary"][metric].get<double>();
  };
  md << "| condition |";
  for (const auto seed : seeds) md << " seed " << seed << " |";
  md << "\n|---|";
  for (std::size_t k = 0; k < seeds.size(); ++k) md << "---:|";
  md << "\n";
  auto write_row = [&](const std::string& label, const char* format, auto cell) {
    md << "| " << label << " |";
    for (const auto seed : seeds) md << " " << number_text(cell(seed), format) << " |";
    md << "\n";
  };
  for (const auto& c : conditions)
    write_row(c.name, "{:.1f}", [&](std::uint64_t seed) { return value(c.name, seed); });
  if (real)
    for (const auto& c : conditions)
      if (c.augmented)
        write_row(c.name + " - " + real->name, "{:+.1f}",
                  [&](std::uint64_t seed) { return value(c.name, seed) - value(real->name, seed); });
  md << "\n";
}

// The table of paired comparisons; a row with fewer than `planned_pairs` pairs is interim.
void write_comparisons_table(std::ostringstream& md, const std::vector<Comparison>& comparisons,
                             std::size_t planned_pairs) {
  md << "| learner | contrast | dataset | pairs | gain | CI | t CI | p | Holm p | |\n"
        "|---|---|---|---:|---:|---|---|---:|---:|---|\n";
  for (const auto& c : comparisons)
    md << "| " << c.learner << " | " << c.treatment << " - " << c.control << " | " << c.dataset << " | " << c.pairs
       << " | " << fmt::format("{:+.1f}", c.gain.estimate) << " | "
       << fmt::format("[{:+.1f}, {:+.1f}]", c.gain.low, c.gain.high) << " | "
       << (c.tested ? fmt::format("[{:+.1f}, {:+.1f}]", c.t_interval.low, c.t_interval.high) : "") << " | "
       << (c.tested ? p_text(c.p) : "") << " | " << (c.tested ? p_text(c.p_holm) : "") << " | "
       << (c.pairs < planned_pairs ? fmt::format("interim: {} of {} seeds", c.pairs, planned_pairs)
           : c.tested && c.p_holm < 0.05 ? (c.gain.estimate > 0 ? "**gain**" : "**loss**")
                                         : "")
       << " |\n";
  md << "\n";
}

// The records of hipode-value-check (deploy/experiments/value-check.sh writes them to
// <results>/value-check/): does V rank a state's candidates by their true return? One row per
// record, by dataset (the augment run's folder) and yardstick policy; nothing when there are none.
void write_value_check_table(std::ostringstream& md, const Experiment& e) {
  const fs::path dir = e.results_dir / "value-check";
  if (!fs::is_directory(dir)) return;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path().extension() == ".json") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  std::ostringstream rows;
  std::size_t count = 0;
  for (const auto& dataset : e.datasets)
    for (const auto& file : files) {
      const Json r = read_json(file);
      const fs::path run = r.value("run", std::string());
      if (run.parent_path().filename() != dataset) continue;
      const fs::path policy = fs::path(r.value("policy", std::string())).parent_path();
      std::string yardstick = (policy.parent_path().parent_path().filename() / policy.parent_path().filename() /
                               policy.filename()).string();
      if (r.value("smoothing", 1) > 1) yardstick += fmt::format(", G over {} rollouts", r.value("smoothing", 1));
      auto interval = [&](std::initializer_list<const char*> keys, const char* format) {
        Json j = r;
        for (const char* k : keys) j = j.value(k, Json::object());
        const Json ci = j.value("ci95", Json::array());
        if (!j.contains("mean") || ci.size() != 2) return std::string("-");
        return fmt::format(fmt::runtime(std::string(format) + " [" + format + ", " + format + "]"),
                           j["mean"].get<double>(), ci[0].get<double>(), ci[1].get<double>());
      };
      rows << "| " << dataset << " | " << run.filename().string() << " | " << yardstick << " | "
           << number_text(number_at(r, {"states"}), "{:.0f}") << " | "
           << number_text(number_at(r, {"candidates"}), "{:.0f}") << " | "
           << interval({"within_state", "rank_correlation"}, "{:.3f}") << " | "
           << number_text(number_at(r, {"within_state", "argmax_is_best"}), "{:.3f}") << " ("
           << number_text(number_at(r, {"within_state", "argmax_is_best_by_chance"}), "{:.2f}") << ") | "
           << interval({"within_state", "true_gain"}, "{:+.2f}") << " | "
           << number_text(number_at(r, {"within_state", "best_gain", "mean"}), "{:.2f}") << " | "
           << number_text(number_at(r, {"noise_floor", "best_gain", "mean"}), "{:.2f}") << " | "
           << number_text(number_at(r, {"within_state", "learned_gain", "mean"}), "{:.2f}") << " | "
           << number_text(number_at(r, {"real_next", "rank_correlation"}), "{:.2f}") << " |\n";
      ++count;
    }
  if (!count) return;
  md << "## Does argmax V pick better next states? (the value check)\n\n"
        "From `" << dir.string() << "` (hipode-value-check): for evenly spaced states of each dataset, the augmenter's "
        "CVAE candidates and the data's own s' are set as MuJoCo's state and rolled out under a fixed TD3+BC policy of "
        "the same dataset (the yardstick); G is the discounted true return, set beside the learned V. Means over "
        "states, 95% bootstrap CIs over states. True gain: G(argmax V) - mean G over the candidates (what selection "
        "earns over a random candidate, NoV's pick); a perfect ranking's gain: max G - mean G; V's promise: "
        "V(argmax V) - mean V. The noise floor: a perfect ranking's gain among copies of the data's s' nudged by a hair "
        "(`noise_floor.scale` std): what G's differences owe to chaos alone. \"G over N rollouts\": each G the mean "
        "over the state and N - 1 copies nudged as the floor's (the floor's copies too).\n\n"
        "| dataset | augmenter | yardstick | states | K | rank corr. of V and G within a state | argmax V is the best "
        "(chance) | true gain | a perfect ranking's gain | its noise floor | V's promise | rank corr. across states "
        "(data's s') |\n"
        "|---|---|---|---:|---:|---|---|---|---:|---:|---:|---:|\n"
     << rows.str() << "\n";
}

// The curve charts an earlier report drew for one dataset and learner (`stem`.png, or one
// `stem`-<k>.png per group of conditions), so a chart the conditions no longer make does not stay.
void remove_curve_charts(const fs::path& plots_dir, const std::string& stem) {
  std::vector<fs::path> drawn;
  for (const auto& entry : fs::directory_iterator(plots_dir)) {
    const std::string name = entry.path().filename().string();
    const bool group = name.size() > stem.size() + 5 && name.rfind(stem + "-", 0) == 0 &&
                       name.compare(name.size() - 4, 4, ".png") == 0 &&
                       std::all_of(name.begin() + std::ptrdiff_t(stem.size() + 1), name.end() - 4,
                                   [](unsigned char ch) { return std::isdigit(ch) != 0; });
    if (name == stem + ".png" || group) drawn.push_back(entry.path());
  }
  for (const auto& path : drawn) fs::remove(path);
}

// The records of hipode-critic-probe (deploy/experiments/critic-values.py --probe writes them to
// <results>/critic-probe/): each TD3+BC run's final critic on the data's real rows and against its
// own policy's true return. One row per dataset and condition, paired by seed with real only;
// nothing when there are none.
void write_critic_probe_table(std::ostringstream& md, const Experiment& e) {
  const fs::path dir = e.results_dir / "critic-probe";
  if (!fs::is_directory(dir)) return;
  // (dataset, condition) -> seed -> {Q1(s, a) on the real rows, G, the error with the target noise}
  std::map<std::pair<std::string, std::string>, std::map<int, std::array<double, 3>>> cells;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".json") continue;
    const Json r = read_json(entry.path());
    const Json files = r.value("files", Json::array());
    const Json truth = r.value("truth", Json::object());
    if (files.empty() || !truth.contains("true_return") || !truth.contains("smoothed_error"))
      throw ExperimentError(entry.path().string() + ": not a hipode-critic-probe record with --true-states");
    // A probe of a run that was still training read a checkpoint, not the final critic.
    if (r.value("step", std::int64_t(-1)) != r.value("steps", std::int64_t(-2)))
      throw ExperimentError(entry.path().string() + ": a probe at step " + r.value("step", Json(nullptr)).dump() +
                            " of " + r.value("steps", Json(nullptr)).dump() +
                            ", not of a finished run: remove it and probe again (critic-values.py --probe)");
    cells[{r.value("dataset", std::string()), r.value("condition", std::string())}][r.value("seed", -1)] = {
        files[0].value("q_data_action", 0.0), truth["true_return"].get<double>(),
        truth["smoothed_error"].get<double>()};
  }
  std::ostringstream rows;
  for (const auto& dataset : e.datasets)
    for (const auto& c : e.conditions) {
      const auto it = cells.find({dataset, c.name});
      if (it == cells.end()) continue;
      const auto real = cells.find({dataset, "real"});
      std::array<double, 3> mean{}, paired{};
      std::size_t pairs = 0;
      for (const auto& [seed, v] : it->second) {
        for (std::size_t k = 0; k < 3; ++k) mean[k] += v[k] / double(it->second.size());
        if (c.name == "real" || real == cells.end() || !real->second.count(seed)) continue;
        ++pairs;
        for (std::size_t k = 0; k < 3; ++k) paired[k] += v[k] - real->second.at(seed)[k];
      }
      auto difference = [&](std::size_t k) {
        return pairs ? fmt::format(" ({:+.1f})", paired[k] / double(pairs)) : std::string();
      };
      rows << fmt::format("| {} | {} | {} | {:.1f}{} | {:.1f}{} | {:+.1f}{} |\n", dataset, c.name, it->second.size(),
                          mean[0], difference(0), mean[1], difference(1), mean[2], difference(2));
    }
  if (rows.str().empty()) return;
  md << "## TD3+BC's critic on the data and against the truth\n\n"
        "From `" << dir.string() << "` (hipode-critic-probe): each run's final critic on the same evenly spaced real "
        "rows, Q1(s, a) with the data's actions; the discounted true return G of the run's actor from evenly spaced "
        "real states, rolled out in MuJoCo; and the critic's error Q1(s, pi(s)) - G with TD3's target smoothing noise "
        "on every action after the first (what its targets value). Means over seeds; in brackets the mean paired "
        "difference to real only over the seeds both have.\n\n"
        "| dataset | condition | seeds | Q1(s, a), real rows | G of its actor | its critic's error |\n"
        "|---|---|---:|---:|---:|---:|\n"
     << rows.str() << "\n";
}

// The conditions that depart from the budget or learn from another's file, one clause each; empty
// when none does.
std::string own_settings(const Experiment& e) {
  std::string out;
  for (const auto& c : e.conditions) {
    std::vector<std::string> parts;
    if (!c.synthetic_from.empty()) parts.push_back("learns from " + c.synthetic_from + "'s synthetic file");
    if (c.synthetic_share) parts.push_back(fmt::format("synthetic share {}", *c.synthetic_share));
    if (c.synthetic_amount) parts.push_back(fmt::format("{} synthetic per real", *c.synthetic_amount));
    if (c.augment_steps) parts.push_back(fmt::format("augmenter models {} steps", *c.augment_steps));
    if (parts.empty()) continue;
    out += (out.empty() ? " Conditions with settings of their own: " : "; ") + c.name + " (";
    for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? ", " : "") + parts[i];
    out += ")";
  }
  return out.empty() ? out : out + ".";
}

// The rule that picks the cells for more seeds (docs/evidence.md, "Statistics"): a cell of the
// goal's contrast whose planned seeds are all in and whose bootstrap CI or t interval contains 0.
// Applied by hand to the description as blocks answer, so the report says where the two part.
void write_more_seeds_rule(std::ostringstream& md, const Experiment& e, const std::vector<Comparison>& comparisons,
                           const Goal& goal, const MoreSeeds& more) {
  std::vector<std::string> picked, missing, unpicked, undecided;
  auto in_description = [&](const std::string& learner, const std::string& dataset) {
    return std::find(more.cells.begin(), more.cells.end(), std::make_pair(learner, dataset)) != more.cells.end();
  };
  auto contains_zero = [](const stats::Interval& i) { return i.low <= 0 && 0 <= i.high; };
  for (const auto& l : e.learners)
    for (const auto& dataset : e.datasets) {
      if (!e.learner_runs_on(l, dataset)) continue;
      const auto c = std::find_if(comparisons.begin(), comparisons.end(), [&](const Comparison& k) {
        return k.learner == l.name && k.dataset == dataset && k.treatment == goal.treatment &&
               k.control == goal.control;
      });
      const std::string cell = l.name + " on " + dataset;
      const bool listed = in_description(l.name, dataset);
      if (c == comparisons.end() || c->pairs < e.seeds.size()) {
        if (!listed) undecided.push_back(cell);
      } else if (contains_zero(c->gain) || contains_zero(c->t_interval)) {
        picked.push_back(cell);
        if (!listed) missing.push_back(cell);
      } else if (listed) {
        unpicked.push_back(cell);
      }
    }
  auto list = [](const std::vector<std::string>& cells) {
    std::string out;
    for (const auto& c : cells) out += (out.empty() ? "" : ", ") + c;
    return out.empty() ? std::string("none") : out;
  };
  md << "The rule for more seeds: a cell gets them once its " << e.seeds.size() << " seeds are in, if the bootstrap "
     << "CI or the t interval of " << goal.treatment << " - " << goal.control << " contains 0. It picks: "
     << list(picked) << ". Still to answer: " << list(undecided) << ".";
  if (!missing.empty()) md << " **Picked but not in `more_seeds`: " << list(missing) << "** (add them).";
  if (!unpicked.empty()) md << " **In `more_seeds` but not picked: " << list(unpicked) << ".**";
  md << "\n\n";
}

}  // namespace

fs::path write_report(const Experiment& e, const std::vector<Job>& jobs, const ReportOptions& options) {
  const fs::path out_dir = options.out_dir.empty() ? e.results_dir : options.out_dir;
  const fs::path plots_dir = out_dir / "plots";
  fs::create_directories(plots_dir);
  const std::string primary = options.primary;
  const std::map<std::string, std::string> metric_names{
      {"last", "last evaluation"}, {"last_k_mean", "mean of the last 5 evaluations"}, {"best", "best evaluation"}};
  if (!metric_names.count(primary)) throw ExperimentError("report: unknown primary metric '" + primary + "'");

  // ---- The records -------------------------------------------------------------------------
  RunsByCell runs;       // the seeds of `seeds`: the answer
  RunsByCell more_runs;  // the cells of `more_seeds`, with every seed: the second look
  std::map<std::string, Json> dataset_records;                            // dataset -> record
  std::map<std::pair<std::string, std::string>, std::vector<Json>> synthetic_records;  // (dataset, condition)
  std::size_t planned_learn = 0, missing = 0, planned_more = 0, missing_more = 0;
  double learn_seconds = 0, other_seconds = 0;
  std::size_t cpu_measured = 0, wall_counted = 0;
  // A record's compute: its CPU time where the runner measured every start of it, else its wall
  // time (train and evaluation seconds for a learner), which overstates it when other work held the CPU.
  auto compute_of = [&](const Json& r, double wall) {
    if (r.contains("cpu_seconds") && !r.value("cpu_seconds_partial", false)) {
      ++cpu_measured;
      return r["cpu_seconds"].get<double>();
    }
    ++wall_counted;
    return wall;
  };
  std::set<std::string> commits, built_from;  // the runners' checkouts; what the programs were built from
  std::size_t built_from_unrecorded = 0;
  for (const auto& j : jobs) {
    if (j.kind == JobKind::kLearn) ++(j.more_seed ? planned_more : planned_learn);
    if (!fs::exists(j.record)) {
      if (j.kind == JobKind::kLearn) ++(j.more_seed ? missing_more : missing);
      continue;
    }
    const Json r = read_json(j.record);
    commits.insert(r.value("commit", "unknown"));
    if (r.contains("built_from")) {
      for (const auto& from : r["built_from"])
        if (from.is_string()) built_from.insert(from.get<std::string>());
    } else {
      ++built_from_unrecorded;
    }
    switch (j.kind) {
      case JobKind::kDataset:
        dataset_records[j.dataset] = r;
        other_seconds += compute_of(r, r.value("wall_seconds", 0.0));
        break;
      case JobKind::kAugment:
        synthetic_records[{j.dataset, j.condition}].push_back(r);
        other_seconds += compute_of(r, r.value("wall_seconds", 0.0));
        break;
      case JobKind::kLearn:
        if (!r.contains("summary") || !r["summary"].contains(primary))
          throw ExperimentError(j.record.string() + ": no summary." + primary);
        if (!j.more_seed) runs[{j.dataset, j.learner, j.condition}][j.seed] = r;
        if (e.more_seeds && e.more_seeds->runs(j.condition) &&
            std::find(e.more_seeds->cells.begin(), e.more_seeds->cells.end(), std::make_pair(j.learner, j.dataset)) !=
                e.more_seeds->cells.end())
          more_runs[{j.dataset, j.learner, j.condition}][j.seed] = r;
        learn_seconds += compute_of(r, r.value("train_seconds", 0.0) + r.value("eval_seconds", 0.0));
        break;
    }
  }
  const Condition* real = nullptr;
  for (const auto& c : e.conditions)
    if (!c.augmented) real = &c;

  std::ostringstream md;
  md << "# Experiment `" << e.name << "`: report\n\n"
     << "Made by `hipode-experiment report " << e.description.string() << "` from the records in `"
     << e.results_dir.string() << "/` alone. " << (planned_learn - missing) << " of " << planned_learn
     << " learner runs have a record" << (missing ? fmt::format(" ({} still to run)", missing) : "")
     << (planned_more ? fmt::format(", and {} of the {} runs of more seeds", planned_more - missing_more, planned_more)
                      : "")
     << ". Budget: "
     << e.budget.learn_steps << " gradient steps, evaluation every " << e.budget.eval_every << " steps over "
     << e.budget.eval_episodes << " episodes; synthetic share " << e.budget.synthetic_share << " of every batch, "
     << e.budget.synthetic_amount << " synthetic transitions per real one; augmenter models "
     << e.budget.augment_steps << " steps each." << own_settings(e) << "\n\n"
     << "Scores are D4RL normalized. **last** = the final evaluation, **last-5** = the mean of the last 5 "
        "evaluations, **best** = the best evaluation (optimistic). Spreads are the standard deviation over seeds. "
        "The tests and aggregates use **"
     << metric_names.at(primary)
     << "** (chosen before any result); under each table, that figure seed by seed and its paired differences to "
        "real only. Compute: "
     << fmt::format("{:.1f}", learn_seconds / 3600) << " core-hours of learners, "
     << fmt::format("{:.1f}", other_seconds / 3600) << " of datasets and augmenters ("
     << (wall_counted == 0   ? std::string("CPU time")
         : cpu_measured == 0 ? std::string("wall time: these records were made before the runner measured CPU "
                                           "time; an overestimate where other work held the CPU")
                             : fmt::format("CPU time of {} records; the wall time of the {} made before the runner "
                                           "measured CPU time, an overestimate where other work held the CPU",
                                           cpu_measured, wall_counted))
     << "). The runners' checkouts: " << code_list(commits) << "; the programs were built from: ";
  if (!built_from.empty()) md << code_list(built_from) << (built_from_unrecorded > 0 ? " and " : "");
  if (built_from_unrecorded > 0)
    md << fmt::format("not recorded for {} records (made before the runner asked the programs)", built_from_unrecorded);
  md << ".\n\n";

  // ---- Scores per dataset and learner ------------------------------------------------------
  md << "## Scores\n\n";
  for (const auto& dataset : e.datasets)
    for (const auto& l : e.learners) {
      if (!e.learner_runs_on(l, dataset)) continue;
      md << "### " << dataset << ", " << l.name << "\n\n";
      write_scores_table(md, e.conditions, runs, dataset, l);
      write_per_seed_table(md, e.conditions, runs, dataset, l, primary, real);
      // Learning curves: every condition's mean over seeds, band = 95% t interval of the mean.
      std::vector<plot::Band> bands;
      std::vector<const Condition*> of_band;  // the condition of each band
      for (const auto& c : e.conditions) {
        const auto it = runs.find({dataset, l.name, c.name});
        if (it == runs.end()) continue;
        std::map<std::int64_t, std::vector<double>> at_step;
        for (const auto& [seed, r] : it->second)
          for (const auto& ev : r["evaluations"]) at_step[ev["step"].get<std::int64_t>()].push_back(ev["score"].get<double>());
        plot::Band band;
        band.name = fmt::format("{} ({} seeds)", c.name, it->second.size());
        for (const auto& [step, scores] : at_step) {
          const double m = stats::mean(scores);
          const double half = scores.size() > 1 ? stats::student_t_quantile(0.5 + options.confidence / 2,
                                                                             double(scores.size() - 1)) *
                                                      stats::sample_std(scores) / std::sqrt(double(scores.size()))
                                                : 0.0;
          band.x.push_back(double(step));
          band.y.push_back(m);
          band.low.push_back(m - half);
          band.high.push_back(m + half);
        }
        bands.push_back(std::move(band));
        of_band.push_back(&c);
      }
      remove_curve_charts(plots_dir, "curves-" + dataset + "-" + l.name);
      // Up to kCurvesPerChart conditions on one chart; a sweep of more gets a chart per group of
      // levers, each beside real only and hipode (the bands of seventeen would hide each other).
      constexpr std::size_t kCurvesPerChart = 5;
      std::vector<std::vector<std::size_t>> charts;  // band indices per chart
      if (!bands.empty() && bands.size() <= kCurvesPerChart) {
        charts.emplace_back();
        for (std::size_t b = 0; b < bands.size(); ++b) charts.back().push_back(b);
      } else if (bands.size() > kCurvesPerChart) {
        std::vector<std::size_t> beside, levers;
        for (std::size_t b = 0; b < bands.size(); ++b)
          (!of_band[b]->augmented || of_band[b]->name == "hipode" ? beside : levers).push_back(b);
        const std::size_t per_chart = beside.size() < kCurvesPerChart ? kCurvesPerChart - beside.size() : 1;
        for (std::size_t k = 0; k < levers.size(); k += per_chart) {
          charts.push_back(beside);
          for (std::size_t b = k; b < std::min(levers.size(), k + per_chart); ++b) charts.back().push_back(levers[b]);
        }
      }
      for (std::size_t k = 0; k < charts.size(); ++k) {
        std::vector<plot::Band> drawn;
        std::string names;
        for (const auto b : charts[k]) {
          drawn.push_back(bands[b]);
          names += (names.empty() ? "" : ", ") + of_band[b]->name;
        }
        const bool one = charts.size() == 1;
        const std::string png =
            "curves-" + dataset + "-" + l.name + (one ? std::string() : "-" + std::to_string(k + 1)) + ".png";
        plot::ChartOptions chart;
        chart.title = fmt::format("{} on {}: normalized score, mean over seeds and 95% CI", l.name, dataset);
        chart.x_label = "gradient step";
        chart.y_label = "D4RL normalized score";
        plot::band_chart((plots_dir / png).string(), drawn, chart);
        md << "![" << dataset << " " << l.name << (one ? std::string() : ": " + names) << "](plots/" << png << ")\n\n";
      }
    }

  // ---- Paired comparisons ------------------------------------------------------------------
  // Every augmented condition against real only, and hipode against every other augmented one.
  std::vector<std::pair<std::string, std::string>> contrasts;  // (treatment, control)
  for (const auto& c : e.conditions)
    if (c.augmented && real) contrasts.emplace_back(c.name, real->name);
  for (const auto& c : e.conditions)
    if (c.augmented && c.name != "hipode" && std::any_of(e.conditions.begin(), e.conditions.end(),
                                                          [](const Condition& x) { return x.name == "hipode"; }))
      contrasts.emplace_back("hipode", c.name);
  std::vector<Comparison> comparisons;
  for (const auto& l : e.learners)
    for (const auto& [treatment, control] : contrasts)
      for (auto& c : compare(e, runs, l, treatment, control, primary, options, planned_datasets(e, l)))
        comparisons.push_back(std::move(c));
  if (e.holm_over_contrasts)
    holm_over_contrasts(e, comparisons, [&](const LearnerSpec& l) { return contrasts.size() * planned_datasets(e, l); });
  // How much wider the t interval is than a percentile bootstrap at the planned number of pairs n:
  // the bootstrap of a mean spreads like a normal of sd s sqrt((n - 1) / n) / sqrt(n).
  std::string t_width_note;
  if (e.seeds.size() >= 2) {
    const double n = double(e.seeds.size()), q = 0.5 + options.confidence / 2;
    const double ratio = stats::student_t_quantile(q, n - 1) /
                         (stats::student_t_quantile(q, std::numeric_limits<double>::infinity()) * std::sqrt((n - 1) / n));
    t_width_note = fmt::format(" (at {} pairs about {:.1f} times as wide: the percentile bootstrap undercovers at so few)",
                               e.seeds.size(), ratio);
  }
  md << "## Paired differences (" << metric_names.at(primary)
     << ", same seed)\n\nGain = treatment - control per seed, averaged; CI = "
     << fmt::format("{:.0f}", options.confidence * 100)
     << "% percentile bootstrap of the mean difference; t CI = the paired t-test's interval"
     << t_width_note << "; p = two-sided paired t-test; Holm = p corrected over "
     << (e.holm_over_contrasts ? "every contrast on every planned dataset of one learner (`holm_family: contrasts`)"
                               : "the planned datasets of one learner and contrast")
     << ", a test not made yet counting as p = 1 "
        "(until every one is in, an upper bound: what it calls significant stays so). **gain** / **loss**: Holm "
        "p < 0.05, said only once every planned seed of the row is in (before that a row is interim: a t-test on two "
        "or three pairs means little).\n\n";
  write_comparisons_table(md, comparisons, e.seeds.size());
  for (const auto& l : e.learners) {
    std::vector<plot::IntervalRow> rows;
    std::vector<std::string> groups;  // the contrasts that have a row, a colour each
    for (const auto& c : comparisons) {
      if (c.learner != l.name) continue;
      const std::string contrast = c.treatment + " - " + c.control;
      auto group = std::find(groups.begin(), groups.end(), contrast);
      if (group == groups.end()) group = groups.insert(groups.end(), contrast);
      rows.push_back({c.dataset + "  " + contrast, c.gain.estimate, c.gain.low, c.gain.high, int(group - groups.begin())});
    }
    if (rows.empty()) continue;
    plot::IntervalChartOptions chart;
    chart.chart.title = fmt::format("{}: paired gain in {} (normalized points), {:.0f}% bootstrap CI", l.name,
                                    metric_names.at(primary), options.confidence * 100);
    chart.chart.x_label = "gain over the control (same seed)";
    // A legend only while each contrast has a colour of its own (a sweep's 31 would repeat them);
    // every row's label names its contrast anyway.
    if (int(groups.size()) <= plot::kDistinctColours) chart.group_names = groups;
    const std::string png = "forest-" + l.name + ".png";
    plot::interval_chart((plots_dir / png).string(), rows, chart);
    md << "![gains of " << l.name << "](plots/" << png << ")\n\n";
  }

  // ---- Aggregates over datasets (rliable) --------------------------------------------------
  md << "## Aggregates over datasets (" << metric_names.at(primary)
     << ")\n\nIQM and mean of all runs pooled over the datasets where every condition shown has runs, with stratified "
        "bootstrap CIs (runs resampled within each dataset); a condition with runs on fewer of the learner's datasets "
        "than the others is left out until it catches up, so that every row pools the same datasets. P(> "
     << (real ? real->name : "real")
     << ") = probability that a run of the condition beats a run of real only on the same dataset, averaged over "
        "datasets (rliable).\n\n| learner | condition | datasets | runs | IQM | mean | P(> "
     << (real ? real->name : "real") << ") |\n|---|---|---:|---:|---|---|---|\n";
  std::vector<std::string> left_out;  // "learner: condition", behind the others
  for (const auto& l : e.learners) {
    // The conditions with runs on the most datasets (a baseline added later is behind until it
    // catches up), and the datasets where all of those have runs.
    std::vector<std::size_t> datasets_with_runs;  // per condition
    for (const auto& c : e.conditions) {
      std::size_t n = 0;
      for (const auto& dataset : e.datasets) n += e.learner_runs_on(l, dataset) && runs.count({dataset, l.name, c.name});
      datasets_with_runs.push_back(n);
    }
    const std::size_t most = *std::max_element(datasets_with_runs.begin(), datasets_with_runs.end());
    std::vector<const Condition*> shown;
    for (std::size_t k = 0; k < e.conditions.size(); ++k)
      if (datasets_with_runs[k] == most)
        shown.push_back(&e.conditions[k]);
      else
        left_out.push_back(l.name + ": " + e.conditions[k].name);
    std::vector<std::string> common;  // datasets with runs of every condition shown
    for (const auto& dataset : e.datasets) {
      if (!e.learner_runs_on(l, dataset)) continue;
      bool all = true;
      for (const auto* c : shown) all &= runs.count({dataset, l.name, c->name}) > 0;
      if (real) all &= runs.count({dataset, l.name, real->name}) > 0;
      if (all) common.push_back(dataset);
    }
    if (common.empty()) continue;
    for (const auto* shown_condition : shown) {
      const Condition& c = *shown_condition;
      std::vector<std::vector<double>> x, y;
      std::size_t n = 0;
      for (const auto& dataset : common) {
        x.push_back(metric_of(runs.at({dataset, l.name, c.name}), primary));
        n += x.back().size();
        if (real) y.push_back(metric_of(runs.at({dataset, l.name, real->name}), primary));
      }
      const std::string label = l.name + c.name;
      const auto iqm = stats::aggregate_iqm(x, options.confidence, options.resamples, seed_of("iqm" + label));
      const auto mean = stats::aggregate_mean(x, options.confidence, options.resamples, seed_of("mean" + label));
      std::string poi;
      if (real && c.augmented) {
        const auto p = stats::probability_of_improvement(x, y, options.confidence, options.resamples, seed_of("poi" + label));
        poi = fmt::format("{:.2f} [{:.2f}, {:.2f}]", p.estimate, p.low, p.high);
      }
      md << "| " << l.name << " | " << c.name << " | " << common.size() << " | " << n << " | "
         << fmt::format("{:.1f} [{:.1f}, {:.1f}]", iqm.estimate, iqm.low, iqm.high) << " | "
         << fmt::format("{:.1f} [{:.1f}, {:.1f}]", mean.estimate, mean.low, mean.high) << " | " << poi << " |\n";
    }
  }
  md << "\n";
  if (!left_out.empty()) {
    std::string list;
    for (const auto& name : left_out) list += (list.empty() ? "" : ", ") + name;
    md << "Left out, with runs on fewer datasets than the others so far: " << list << ".\n\n";
  }

  // ---- The goal ----------------------------------------------------------------------------
  if (e.goal) {
    const Goal& g = *e.goal;
    md << "## The goal, checked\n\nSet in `" << e.description.string()
       << "` before any result. Gains are paired (same seed) in " << metric_names.at(primary)
       << "; a pooled gain is the mean over every pair of the learner's datasets, its CI a stratified bootstrap "
          "(pairs resampled within each dataset). The CI of a dataset's gain is the bootstrap one, as the protocol "
          "fixed; beside it, how many datasets the stricter t interval puts above 0. A criterion is decided once "
          "every planned pair is in.\n\n"
          "| learner | criterion | wanted | measured | met |\n|---|---|---|---|---|\n";
    std::vector<std::string> verdicts;
    for (const auto& l : e.learners) {
      const std::size_t planned = planned_datasets(e, l);
      // Every planned pair of every contrast the goal names is in.
      auto complete = [&](const std::vector<Comparison>& cs) {
        return cs.size() == planned &&
               std::all_of(cs.begin(), cs.end(), [&](const Comparison& c) { return c.pairs == e.seeds.size(); });
      };
      auto pooled = [&](const std::vector<Comparison>& cs, const std::string& label) {
        std::vector<std::vector<double>> per_dataset;
        for (const auto& c : cs) per_dataset.push_back(c.differences);
        return stats::aggregate_mean(per_dataset, options.confidence, options.resamples, seed_of("goal" + l.name + label));
      };
      const std::string contrast = g.treatment + " - " + g.control;
      const auto vs_control = compare(e, runs, l, g.treatment, g.control, primary, options, planned);
      bool decided = complete(vs_control);
      std::size_t pairs_in = 0, pairs_planned = 0;  // over every contrast the goal names
      auto count_pairs = [&](const std::vector<Comparison>& cs) {
        for (const auto& c : cs) pairs_in += c.pairs;
        pairs_planned += planned * e.seeds.size();
      };
      count_pairs(vs_control);
      struct Row {
        std::string criterion, wanted, measured;
        bool met;
      };
      std::vector<Row> rows;
      if (!vs_control.empty()) {
        const auto gain = pooled(vs_control, contrast);
        rows.push_back({contrast + ", pooled over datasets", fmt::format("at least {:+.1f}", g.mean_gain),
                        fmt::format("{:+.1f} [{:+.1f}, {:+.1f}]", gain.estimate, gain.low, gain.high),
                        gain.estimate >= g.mean_gain});
      }
      std::size_t above_zero = 0, t_above_zero = 0;
      std::string losses;
      for (const auto& c : vs_control) {
        above_zero += c.gain.low > 0 ? 1 : 0;
        t_above_zero += c.tested && c.t_interval.low > 0 ? 1 : 0;
        if (c.tested && c.p_holm < 0.05 && c.gain.estimate < 0) losses += (losses.empty() ? "" : ", ") + c.dataset;
      }
      const auto needed = std::size_t(std::ceil(g.ci_above_zero * double(planned) - 1e-9));
      rows.push_back({"datasets where the CI of " + contrast + " lies above 0",
                      fmt::format("at least {} of {}", needed, planned),
                      fmt::format("{} of {} (t interval: {})", above_zero, vs_control.size(), t_above_zero),
                      above_zero >= needed});
      if (g.no_significant_loss)
        rows.push_back({"datasets with a significant loss (Holm p < 0.05)", "none", losses.empty() ? "none" : losses,
                        losses.empty()});
      for (const auto& other : g.above) {
        const auto vs_other = compare(e, runs, l, g.treatment, other, primary, options, planned);
        decided &= complete(vs_other);
        count_pairs(vs_other);
        if (vs_other.empty()) {
          rows.push_back({g.treatment + " - " + other + ", pooled over datasets", "above 0", "no pairs", false});
          continue;
        }
        const auto gain = pooled(vs_other, g.treatment + " - " + other);
        rows.push_back({g.treatment + " - " + other + ", pooled over datasets", "above 0",
                        fmt::format("{:+.1f} [{:+.1f}, {:+.1f}]", gain.estimate, gain.low, gain.high),
                        gain.estimate > 0});
      }
      std::size_t met = 0;
      for (const auto& r : rows) {
        met += r.met ? 1 : 0;
        md << "| " << l.name << " | " << r.criterion << " | " << r.wanted << " | " << r.measured << " | "
           << (decided ? (r.met ? "yes" : "**no**") : "(interim)") << " |\n";
      }
      verdicts.push_back(decided ? fmt::format("**{}: the goal is {}** ({} of {} criteria met).", l.name,
                                               met == rows.size() ? "met" : "not met", met, rows.size())
                                 : fmt::format("**{}: not decided yet** ({} of the {} planned pairs in).", l.name,
                                               pairs_in, pairs_planned));
    }
    md << "\n";
    for (const auto& v : verdicts) md << v << "\n\n";
  }

  // ---- More seeds: the second look --------------------------------------------------------
  if (e.more_seeds) {
    const MoreSeeds& more = *e.more_seeds;
    std::string seed_list;
    for (const auto s : more.seeds) seed_list += (seed_list.empty() ? "" : ", ") + std::to_string(s);
    const std::size_t all_seeds = e.seeds.size() + more.seeds.size();
    std::vector<Condition> more_conditions;  // the conditions they run, and the contrasts among them
    for (const auto& c : e.conditions)
      if (more.runs(c.name)) more_conditions.push_back(c);
    std::vector<std::pair<std::string, std::string>> more_contrasts;
    for (const auto& [treatment, control] : contrasts)
      if (more.runs(treatment) && more.runs(control)) more_contrasts.emplace_back(treatment, control);
    md << "## More seeds: a second look\n\nSeeds " << seed_list << " (`more_seeds` in `" << e.description.string()
       << "`), added to the cells below after their first " << e.seeds.size()
       << " seeds had answered, and counted here with them. Everything above, the goal included, is the answer of "
          "the first "
       << e.seeds.size()
       << " seeds alone; this section does not replace it. Because the seeds were added after a look at the "
          "data, the p-values below are not those of a test of fixed size (they are optimistic): read the CIs, "
          "and the p-values as a second look. Holm corrects over the cells of one learner "
       << (e.holm_over_contrasts ? "listed here, every contrast in one family." : "and contrast listed here.");
    if (!more.augment_seeds.empty()) {
      std::string list;
      for (const auto a : more.augment_seeds) list += (list.empty() ? "" : ", ") + std::to_string(a);
      md << " The added seeds learn from synthetic files of their own (augmenter seed " << list
         << ", `more_seeds.augment_seeds`); the first seeds' files are those of `augment_seeds`.";
    }
    if (more_conditions.size() < e.conditions.size()) {
      std::string list;
      for (const auto& c : more_conditions) list += (list.empty() ? "`" : ", `") + c.name + "`";
      md << " They run " << list << " alone (`more_seeds.conditions`), and compare them among themselves.";
    }
    md << "\n\n";
    if (e.goal) write_more_seeds_rule(md, e, comparisons, *e.goal, more);
    for (const auto& [learner, dataset] : more.cells) {
      const LearnerSpec& l = e.learner(learner);
      md << "### " << dataset << ", " << l.name << ", " << all_seeds << " seeds\n\n";
      write_scores_table(md, more_conditions, more_runs, dataset, l);
      write_per_seed_table(md, more_conditions, more_runs, dataset, l, primary, real);
    }
    std::vector<Comparison> second_look;
    auto cells_of = [&](const LearnerSpec& l) {
      return std::size_t(std::count_if(more.cells.begin(), more.cells.end(),
                                       [&](const auto& cell) { return cell.first == l.name; }));
    };
    for (const auto& l : e.learners)
      for (const auto& [treatment, control] : more_contrasts)
        for (auto& c : compare(e, more_runs, l, treatment, control, primary, options, cells_of(l)))
          second_look.push_back(std::move(c));
    if (e.holm_over_contrasts)
      holm_over_contrasts(e, second_look, [&](const LearnerSpec& l) { return more_contrasts.size() * cells_of(l); });
    md << "Paired differences over every seed (" << metric_names.at(primary) << "):\n\n";
    write_comparisons_table(md, second_look, all_seeds);
  }

  // ---- The synthetic data ------------------------------------------------------------------
  md << "## The synthetic data and its fidelity against the simulator\n\n"
        "State error: |s' - s'_true| / std of the real data, per row the mean over dimensions, where s'_true is "
        "MuJoCo's next state from the row's (s, a); reward error against the task's reward rule; terminals against "
        "the task's health rule on s'_true. Real data measures the yardstick (about 0).\n\n"
        "Rows whose velocities the observation clipped cannot be restored exactly and are measured apart "
        "(hipode-fidelity); the table gives the restorable rows.\n\n"
        "| dataset | data | rows measured | clipped | accepted | value lift | state error median | p90 | rows > 0.1 | "
        "reward MAE | false terminals | missed terminals |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& dataset : e.datasets) {
    auto row = [&](const std::string& data, const Json& fidelity, const Json& augment) {
      md << "| " << dataset << " | " << data << " | " << number_text(number_at(fidelity, {"rows_measured"}), "{:.0f}")
         << " | " << number_text(number_at(fidelity, {"clipped_rows"}), "{:.0f}") << " | "
         << number_text(number_at(augment, {"acceptance_rate"}), "{:.3f}") << " | "
         << number_text(number_at(augment, {"value_lift"}), "{:+.2f}") << " | "
         << number_text(number_at(fidelity, {"restorable", "state", "median"}), "{:.3g}") << " | "
         << number_text(number_at(fidelity, {"restorable", "state", "p90"}), "{:.3g}") << " | "
         << number_text(number_at(fidelity, {"restorable", "state", "fraction_over_0.1"}), "{:.3f}") << " | "
         << number_text(number_at(fidelity, {"restorable", "reward", "mean_abs_error"}), "{:.3g}") << " | "
         << number_text(number_at(fidelity, {"restorable", "terminal", "false_terminals"}), "{:.0f}") << " | "
         << number_text(number_at(fidelity, {"restorable", "terminal", "missed_terminals"}), "{:.0f}") << " |\n";
    };
    if (dataset_records.count(dataset)) row("real", dataset_records[dataset]["fidelity"], Json::object());
    for (const auto& c : e.conditions) {
      const auto it = synthetic_records.find({dataset, c.name});
      if (it == synthetic_records.end()) continue;
      for (const auto& r : it->second)
        row(fmt::format("{} (a{})", c.name, r.value("augment_seed", 0)), r["fidelity"], r.value("augment", Json::object()));
    }
  }
  md << "\n";
  write_value_check_table(md, e);
  write_critic_probe_table(md, e);

  const fs::path report = out_dir / "report.md";
  std::ofstream out(report);
  out << md.str();
  if (!out) throw ExperimentError("cannot write " + report.string());
  return report;
}

}  // namespace hipode::experiment
