// hipode-make-datasets: makes the D4RL-style datasets of the recipe files (deploy/datasets/<task>.yaml;
// all of them unless --task names some) with hipode-collect, into <out-dir>/<task>-<kind>[-x<scale>].hdf5;
// a file that exists and matches its recipe (readable, the recipe's size, seed and segments in its metadata) and
// was made by this build (its "build" metadata: instruction set and compiler) is kept.
// Prints each dataset's size and episode returns (mean/min/max, over its episodes; an episode
// cut off by the end of the file is left out when there are others).
// Exit code: 0 done, 1 a dataset could not be made, 2 bad arguments or recipe.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "data/d4rl_hdf5.hpp"
#include "recipe.hpp"
#include "runtime/build_info.hpp"
#include "runtime/child_process.hpp"
#include "tasks/task.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace hipode;
using launch::Kind;
using launch::Recipe;
using launch::SegmentRecipe;
using namespace std::chrono_literals;

namespace {

std::string scale_text(double scale) {
  std::ostringstream s;
  s << scale;
  return s.str();
}

std::string self_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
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

// One dataset to make: a kind of a recipe at a scale.
struct Job {
  const Recipe* recipe;
  const Kind* kind;
  double scale;
};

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

int main(int argc, char** argv) {
  CLI::App app{"Make the D4RL-style datasets of the recipe files (deploy/datasets/<task>.yaml) with hipode-collect.\n"
               "  hipode-make-datasets                      every kind of every task at D4RL size\n"
               "  hipode-make-datasets --task hopper --kind medium-replay --scale 0.2"};
  std::string recipes_dir = std::string(HIPODE_SOURCE_DIR) + "/deploy/datasets", out_dir = "data", bin_dir = self_dir();
  std::vector<std::string> tasks, kinds;
  double scale = 1;
  bool use_default = false, force = false, json_out = false, list = false;
  app.add_option("--task", tasks, "the recipe file <recipes>/<task>.yaml (repeatable; default: every recipe there)");
  app.add_option("--kind", kinds, "kinds to make (repeatable; default: every kind of each recipe)");
  auto* scale_option = app.add_option("--scale", scale, "multiply every segment's steps by this")
                           ->check(CLI::Range(1e-6, 100.0))
                           ->capture_default_str();
  app.add_flag("--default", use_default,
               "each recipe's default kind and scale (the main job's embedded dataset); recipes without one are "
               "skipped unless named by --task")
      ->excludes(scale_option);
  app.add_option("--recipes", recipes_dir, "folder of the recipe files")->capture_default_str();
  app.add_option("--out-dir", out_dir, "where the files go")->capture_default_str();
  app.add_option("--bin-dir", bin_dir, "where hipode-collect is")->capture_default_str();
  app.add_flag("--force", force, "make the files again even if they match their recipe");
  app.add_flag("--list", list, "print the file each kind would make and exit");
  app.add_flag("--json", json_out, "print a JSON summary as the last stdout line");
  CLI11_PARSE(app, argc, argv);

  const bool tasks_named = !tasks.empty();
  if (!tasks_named) tasks = all_recipe_tasks(recipes_dir);
  if (tasks.empty()) {
    std::cerr << "hipode-make-datasets: no recipe files (*.yaml) in " << recipes_dir << std::endl;
    return 2;
  }
  // Read and check every recipe and kind before making anything: a typo fails in a second, not
  // after an hour of collection.
  std::vector<Recipe> recipes;
  recipes.reserve(tasks.size());
  for (const std::string& task : tasks) {
    const std::string recipe_path = recipes_dir + "/" + task + ".yaml";
    if (!fs::exists(recipe_path)) {
      std::cerr << "hipode-make-datasets: no recipe for task '" << task << "': " << recipe_path
                << " does not exist (recipes:";
      for (const std::string& t : all_recipe_tasks(recipes_dir)) std::cerr << " " << t;
      std::cerr << ")" << std::endl;
      return 2;
    }
    try {
      recipes.push_back(launch::read_recipe(recipe_path));
    } catch (const std::exception& e) {
      std::cerr << "hipode-make-datasets: " << e.what() << std::endl;
      return 2;
    }
  }
  std::vector<Job> jobs;
  for (size_t t = 0; t < recipes.size(); ++t) {
    const Recipe& recipe = recipes[t];
    const std::string recipe_path = recipes_dir + "/" + tasks[t] + ".yaml";
    std::vector<std::string> names = kinds;
    double job_scale = scale;
    if (use_default) {
      if (recipe.default_kind.empty()) {
        if (!tasks_named) continue;
        std::cerr << "hipode-make-datasets: " << recipe_path << " has no 'default'" << std::endl;
        return 2;
      }
      names = {recipe.default_kind};
      job_scale = recipe.default_scale;
    }
    if (names.empty())
      for (const Kind& k : recipe.kinds) names.push_back(k.name);
    for (const std::string& name : names) {
      const Kind* kind = recipe.find(name);
      if (!kind) {
        std::cerr << "hipode-make-datasets: " << recipe_path << " has no kind '" << name << "' (kinds:";
        for (const Kind& k : recipe.kinds) std::cerr << " " << k.name;
        std::cerr << ")" << std::endl;
        return 2;
      }
      jobs.push_back({&recipe, kind, job_scale});
    }
  }
  if (jobs.empty()) {
    std::cerr << "hipode-make-datasets: no recipe in " << recipes_dir << " has a 'default'" << std::endl;
    return 2;
  }
  // Paths in the recipe are relative to the repository root (two folders above the recipes).
  const fs::path root = fs::weakly_canonical(fs::absolute(recipes_dir) / ".." / "..");
  // An actor file as written if it exists from here, else under the repository root; "" if neither.
  const auto resolve_actor = [&](const std::string& actor) -> std::string {
    if (fs::exists(actor)) return actor;
    return fs::exists(root / actor) ? (root / actor).string() : "";
  };
  for (const Job& j : jobs)
    for (const SegmentRecipe& s : j.kind->segments)
      if (s.policy.rfind("actor:", 0) == 0 && resolve_actor(s.policy.substr(6)).empty()) {
        std::cerr << "hipode-make-datasets: " << j.recipe->task << " " << j.kind->name << ": actor file "
                  << s.policy.substr(6) << " not found (relative to " << root.string() << ")" << std::endl;
        return 2;
      }
  const auto file_of = [&](const Job& j) {
    return out_dir + "/" + j.recipe->task + "-" + j.kind->name + (j.scale == 1 ? "" : "-x" + scale_text(j.scale)) +
           ".hdf5";
  };
  if (list) {
    for (const Job& j : jobs) std::cout << file_of(j) << "\n";
    return 0;
  }
  std::error_code ec;
  fs::create_directories(out_dir + "/logs", ec);
  if (ec) {
    std::cerr << "hipode-make-datasets: cannot make " << out_dir << ": " << ec.message() << std::endl;
    return 2;
  }

  json summary = json::array();
  std::ostringstream table;
  table << std::left << std::setw(48) << "file" << std::setw(12) << "transitions" << std::setw(10) << "episodes"
        << std::setw(10) << "mean" << std::setw(10) << "min" << std::setw(10) << "max" << std::setw(12)
        << "normalized" << std::setw(10) << "seconds"
        << "made\n";
  int failures = 0;
  for (size_t n = 0; n < jobs.size(); ++n) {
    const Job& job = jobs[n];
    const Recipe& recipe = *job.recipe;
    const Kind* kind = job.kind;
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
      if (force) why = "--force";
    }
    if (!why.empty()) {
      made = "made";
      uint64_t rows = 0;
      for (const SegmentRecipe& s : segments) rows += s.steps;
      std::cerr << "hipode-make-datasets: [" << n + 1 << "/" << jobs.size() << "] making " << file << ", " << rows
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
      runtime::ChildProcess collect(bin_dir + "/hipode-collect", args, log + ".out", log + ".err", "collect",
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
    summary.push_back(j);
  }
  std::cout << table.str();
  if (json_out) std::cout << json{{"tasks", tasks}, {"datasets", summary}}.dump() << std::endl;
  return failures ? 1 : 0;
}
