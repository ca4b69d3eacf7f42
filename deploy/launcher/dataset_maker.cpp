#include "dataset_maker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>
#include <utility>
#include <variant>

#include "data/d4rl_hdf5.hpp"
#include "runtime/build_info.hpp"
#include "runtime/child_process.hpp"
#include "tasks/task.hpp"

namespace hipode::launch {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string scale_text(double scale) {
  std::ostringstream s;
  s << scale;
  return s.str();
}

struct Stats {
  size_t transitions = 0, episodes = 0;
  double mean = 0, min = 0, max = 0;
};

Stats episode_stats(const data::Dataset& d) {
  Stats s;
  s.transitions = d.size();
  auto episodes = data::segment_episodes(d);
  if (episodes.size() > 1 && !episodes.back().complete()) episodes.pop_back();
  std::vector<double> returns;
  for (const auto& e : episodes) {
    double sum = 0;
    for (size_t i = e.begin; i < e.end; ++i) sum += d.rewards[i];
    returns.push_back(sum);
  }
  s.episodes = returns.size();
  if (!returns.empty()) {
    s.min = *std::min_element(returns.begin(), returns.end());
    s.max = *std::max_element(returns.begin(), returns.end());
    for (double r : returns) s.mean += r / double(returns.size());
  }
  return s;
}

template <class T>
std::optional<T> meta(const data::Dataset& d, const std::string& key) {
  const auto it = d.metadata.find(key);
  if (it == d.metadata.end() || !std::holds_alternative<T>(it->second)) return std::nullopt;
  return std::get<T>(it->second);
}

// Why the file does not match the recipe, or "" if it does.
std::string mismatch(const data::Dataset& d, const Recipe& r, const std::vector<SegmentRecipe>& segments) {
  uint64_t total = 0;
  for (const auto& s : segments) total += s.steps;
  if (d.size() != total) return "has " + std::to_string(d.size()) + " transitions, the recipe " + std::to_string(total);
  if (meta<int64_t>(d, "seed") != int64_t(r.seed)) return "another seed";
  if (const auto build = meta<std::string>(d, "build"); build != runtime::build_description())
    return "made by another build (" + build.value_or("unrecorded") + "; this one is " + runtime::build_description() +
           ")";
  if (meta<std::string>(d, "task") != r.task) return "another task";
  if (meta<int64_t>(d, "segment_count") != int64_t(segments.size())) return "another number of segments";
  for (size_t k = 0; k < segments.size(); ++k) {
    const std::string key = "segments/" + std::to_string(k) + "/";
    if (meta<int64_t>(d, key + "steps") != int64_t(segments[k].steps) ||
        meta<std::string>(d, key + "policy") != segments[k].policy || meta<double>(d, key + "noise") != segments[k].noise ||
        meta<int64_t>(d, key + "sample") != int64_t(segments[k].sample))
      return "segment " + std::to_string(k) + " differs from the recipe";
  }
  return "";
}

std::string fixed(double v, int digits = 1) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// Every recipe file of the folder, by task name (sorted).
std::vector<std::string> all_recipe_tasks(const std::string& recipes_dir) {
  std::vector<std::string> tasks;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(recipes_dir, ec))
    if (entry.path().extension() == ".yaml") tasks.push_back(entry.path().stem().string());
  std::sort(tasks.begin(), tasks.end());
  return tasks;
}

}  // namespace

DatasetMaker::DatasetMaker(DatasetRequest request) : request_(std::move(request)) {
  const std::string& recipes_dir = request_.recipes_dir;
  std::vector<std::string>& tasks = request_.tasks;
  const bool tasks_named = !tasks.empty();
  if (!tasks_named) tasks = all_recipe_tasks(recipes_dir);
  if (tasks.empty()) throw DatasetPlanError("no recipe files (*.yaml) in " + recipes_dir);
  recipes_.reserve(tasks.size());
  for (const std::string& task : tasks) {
    const std::string recipe_path = recipes_dir + "/" + task + ".yaml";
    if (!fs::exists(recipe_path)) {
      std::string known;
      for (const std::string& t : all_recipe_tasks(recipes_dir)) known += " " + t;
      throw DatasetPlanError("no recipe for task '" + task + "': " + recipe_path + " does not exist (recipes:" + known +
                             ")");
    }
    try {
      recipes_.push_back(read_recipe(recipe_path));
    } catch (const std::exception& e) {
      throw DatasetPlanError(e.what());
    }
  }
  for (std::size_t t = 0; t < recipes_.size(); ++t) {
    const Recipe& recipe = recipes_[t];
    const std::string recipe_path = recipes_dir + "/" + tasks[t] + ".yaml";
    std::vector<std::string> names = request_.kinds;
    double job_scale = request_.scale;
    if (request_.use_default) {
      if (recipe.default_kind.empty()) {
        if (!tasks_named) continue;
        throw DatasetPlanError(recipe_path + " has no 'default'");
      }
      names = {recipe.default_kind};
      job_scale = recipe.default_scale;
    }
    if (names.empty())
      for (const Kind& k : recipe.kinds) names.push_back(k.name);
    for (const std::string& name : names) {
      const Kind* kind = recipe.find(name);
      if (!kind) {
        std::string known;
        for (const Kind& k : recipe.kinds) known += " " + k.name;
        throw DatasetPlanError(recipe_path + " has no kind '" + name + "' (kinds:" + known + ")");
      }
      jobs_.push_back({t, std::size_t(kind - recipe.kinds.data()), job_scale});
    }
  }
  if (jobs_.empty()) throw DatasetPlanError("no recipe in " + recipes_dir + " has a 'default'");
  // Paths in the recipe are relative to the repository root (two folders above the recipes).
  root_ = fs::weakly_canonical(fs::absolute(recipes_dir) / ".." / "..").string();
  for (const Job& j : jobs_)
    for (const SegmentRecipe& s : recipes_[j.recipe].kinds[j.kind].segments)
      if (s.policy.rfind("actor:", 0) == 0 && resolve_actor(s.policy.substr(6)).empty())
        throw DatasetPlanError(recipes_[j.recipe].task + " " + recipes_[j.recipe].kinds[j.kind].name + ": actor file " +
                               s.policy.substr(6) + " not found (relative to " + root_ + ")");
}

// An actor file as written if it exists from here, else under the repository root; "" if neither.
std::string DatasetMaker::resolve_actor(const std::string& actor) const {
  if (fs::exists(actor)) return actor;
  return fs::exists(fs::path(root_) / actor) ? (fs::path(root_) / actor).string() : "";
}

std::string DatasetMaker::file_of(const Job& j) const {
  return request_.out_dir + "/" + recipes_[j.recipe].task + "-" + recipes_[j.recipe].kinds[j.kind].name +
         (j.scale == 1 ? "" : "-x" + scale_text(j.scale)) + ".hdf5";
}

std::vector<std::string> DatasetMaker::files() const {
  std::vector<std::string> out;
  for (const Job& j : jobs_) out.push_back(file_of(j));
  return out;
}

int DatasetMaker::make(std::ostream& table) {
  const std::string& out_dir = request_.out_dir;
  std::error_code ec;
  fs::create_directories(out_dir + "/logs", ec);
  if (ec) throw DatasetPlanError("cannot make " + out_dir + ": " + ec.message());
  summary_ = json::array();
  table << std::left << std::setw(48) << "file" << std::setw(12) << "transitions" << std::setw(10) << "episodes"
        << std::setw(10) << "mean" << std::setw(10) << "min" << std::setw(10) << "max" << std::setw(12)
        << "normalized" << std::setw(10) << "seconds"
        << "made\n";
  int failures = 0;
  for (std::size_t n = 0; n < jobs_.size(); ++n) {
    const Job& job = jobs_[n];
    const Recipe& recipe = recipes_[job.recipe];
    const Kind* kind = &recipe.kinds[job.kind];
    const std::string file = file_of(job);
    std::vector<SegmentRecipe> segments = kind->segments;
    for (SegmentRecipe& s : segments) {
      s.steps = std::max<uint64_t>(1, uint64_t(std::llround(double(s.steps) * job.scale)));
      if (s.policy.rfind("actor:", 0) == 0) s.policy = "actor:" + resolve_actor(s.policy.substr(6));
    }
    std::string made = "kept";
    const auto start = std::chrono::steady_clock::now();
    std::string why = "missing";
    if (fs::exists(file)) {
      try {
        const data::Dataset existing = data::read_d4rl(file);
        why = mismatch(existing, recipe, segments);
      } catch (const std::exception& e) {
        why = std::string("unreadable: ") + e.what();
      }
      if (request_.force) why = "--force";
    }
    if (!why.empty()) {
      made = "made";
      uint64_t rows = 0;
      for (const SegmentRecipe& s : segments) rows += s.steps;
      std::cerr << "hipode-make-datasets: [" << n + 1 << "/" << jobs_.size() << "] making " << file << ", " << rows
                << " transitions (" << why << ")" << std::endl;
      std::vector<std::string> args{"--task", recipe.task, "--seed", std::to_string(recipe.seed), "--actor-hidden"};
      std::string hidden;
      for (int h : recipe.actor_hidden) hidden += (hidden.empty() ? "" : ",") + std::to_string(h);
      args.push_back(hidden);
      for (const SegmentRecipe& s : segments) {
        std::ostringstream spec;
        spec << "policy=" << s.policy << ",steps=" << s.steps << std::setprecision(17);
        if (s.noise > 0) spec << ",noise=" << s.noise;
        if (s.sample) spec << ",sample=1";
        if (!s.name.empty()) spec << ",name=" << s.name;
        args.insert(args.end(), {"--segment", spec.str()});
      }
      const std::string partial = file + ".partial";
      args.insert(args.end(), {"--out", partial});
      const std::string log = out_dir + "/logs/" + recipe.task + "-" + kind->name;
      runtime::ChildProcess collect(request_.bin_dir + "/hipode-collect", args, log + ".out", log + ".err", "collect",
                                    runtime::ChildOptions::stopping_with_parent());
      const int code = collect.wait(std::chrono::hours(24 * 365)).value_or(-1);
      if (code != 0) {
        std::cerr << "hipode-make-datasets: hipode-collect failed for " << file << " (" << runtime::describe_exit(code)
                  << "); " << log << ".err ends:\n"
                  << collect.stderr_tail(10) << std::endl;
        fs::remove(partial, ec);
        ++failures;
        continue;
      }
      fs::rename(partial, file, ec);
      if (ec) {
        std::cerr << "hipode-make-datasets: cannot rename " << partial << ": " << ec.message() << std::endl;
        ++failures;
        continue;
      }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    data::Dataset d;
    try {
      d = data::read_d4rl(file);
    } catch (const std::exception& e) {
      std::cerr << "hipode-make-datasets: " << e.what() << std::endl;
      ++failures;
      continue;
    }
    const Stats s = episode_stats(d);
    const double normalized = tasks::d4rl_normalized_score(tasks::parse_task_id(recipe.task), s.mean);
    table << std::left << std::setw(48) << file << std::setw(12) << s.transitions << std::setw(10) << s.episodes
          << std::setw(10) << fixed(s.mean) << std::setw(10) << fixed(s.min) << std::setw(10) << fixed(s.max)
          << std::setw(12) << fixed(normalized) << std::setw(10) << fixed(seconds) << made << "\n";
    json j{{"task", recipe.task},
           {"kind", kind->name},
           {"file", file},
           {"transitions", s.transitions},
           {"episodes", s.episodes},
           {"mean_return", s.mean},
           {"min_return", s.min},
           {"max_return", s.max},
           {"normalized_mean_return", normalized},
           {"seconds", seconds},
           {"made", made == "made"},
           {"scale", job.scale},
           {"segments", json::array()}};
    for (size_t k = 0; k < segments.size(); ++k) {
      const std::string key = "segments/" + std::to_string(k) + "/";
      j["segments"].push_back({{"name", segments[k].name},
                               {"steps", segments[k].steps},
                               {"episodes", meta<int64_t>(d, key + "episodes_started").value_or(-1)},
                               {"mean_return", meta<double>(d, key + "mean_episode_return").value_or(NAN)},
                               {"min_return", meta<double>(d, key + "min_episode_return").value_or(NAN)},
                               {"max_return", meta<double>(d, key + "max_episode_return").value_or(NAN)}});
    }
    summary_.push_back(j);
  }
  return failures;
}

}  // namespace hipode::launch
