// hipode-bench-env: env steps/s per task (uniform random actions, with resets) beside
// mujoco-testspeed on the same model file, compared per mj_step.
//
//   hipode-bench-env [--tasks hopper,walker2d] [--env-steps N] [--repeats R] [--json]
//
// Per task it reports the best of R runs (others may share the cores) of
//   env          Episode::step with random actions and Episode::reset on done: env steps/s and
//                mj_steps/s (= env steps/s x frame_skip);
//   raw          a bare mj_step loop in this process over the same model (testspeed's loop);
//   testspeed    `mujoco-testspeed <model.xml> <nstep> 1 0.01`, its "Steps per second".
// The figure of merit is env mj_steps/s / testspeed steps/s (goal >= 0.9).
//
// Collection (what hipode-collect does, in process): --collect-steps transitions recorded as D4RL
// rows (actors::record_episode: observation, action, reward, flags, next observation, qpos/qvel)
//   random       uniform random policy;
//   actor        the newest committed behaviour actor deploy/behaviour/<task>/actor-*.ckpt
//                (256x256 MLP, one forward per step), sampled as the dataset recipes do;
//   hdf5 write   write_d4rl of the rows (gzip 4, as D4RL's h5py files) to a temporary file.
// Their peer is the env's own steps/s, measured in the same run: the ceiling of collection.
#include "data/d4rl_hdf5.hpp"
#include "actors/policies.hpp"
#include "actors/rollout.hpp"
#include "tasks/task.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <regex>
#include <sstream>
#include <thread>

namespace {

using hipode::tasks::Episode;
using hipode::tasks::Rng;
using hipode::tasks::Task;
using Clock = std::chrono::steady_clock;

struct EnvFigures {
  double env_steps_per_s = 0;
  double mj_steps_per_s = 0;
  double episodes = 0;
  double contacts_per_step = 0;
  double mj_step_share = 0;  // fraction of the time inside mj_step (timed runs only)
};

double now_ms() { return std::chrono::duration<double, std::milli>(Clock::now().time_since_epoch()).count(); }

// timed: MuJoCo's own timers (mjcb_time) measure the time inside mj_step, so the env's
// overhead (reset, observation, reward, action sampling) is known independently of the state.
EnvFigures measure_env(const std::shared_ptr<const Task>& task, long env_steps, std::uint64_t seed,
                       bool timed = false) {
  if (timed) mjcb_time = now_ms;
  double mj_step_ms = 0;
  Episode episode(task);
  Rng action_rng(seed);
  std::vector<double> action(task->action_dim());
  long episodes = 1;
  long contacts = 0;
  episode.reset(seed);
  const auto start = Clock::now();
  for (long i = 0; i < env_steps; ++i) {
    hipode::tasks::sample_uniform_action(*task, action_rng, action);
    episode.step(std::span<const double>(action));
    contacts += episode.data()->ncon;
    if (episode.done()) {
      mj_step_ms += episode.data()->timer[mjTIMER_STEP].duration;  // reset clears the timers
      episode.reset(seed + static_cast<std::uint64_t>(episodes));
      ++episodes;
    }
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  mj_step_ms += episode.data()->timer[mjTIMER_STEP].duration;
  mjcb_time = nullptr;
  EnvFigures f;
  f.mj_step_share = timed ? mj_step_ms / (1000.0 * seconds) : 0.0;
  f.env_steps_per_s = static_cast<double>(env_steps) / seconds;
  f.mj_steps_per_s = f.env_steps_per_s * task->facts().frame_skip;
  f.episodes = static_cast<double>(episodes);
  f.contacts_per_step = static_cast<double>(contacts) / static_cast<double>(env_steps);
  return f;
}

// testspeed's loop: ctrl = ctrlnoise * N(0, 1), mj_step, only mj_step timed as a whole.
struct RawFigures {
  double mj_steps_per_s = 0;
  double contacts_per_step = 0;
};

RawFigures measure_raw_mj_step(const Task& task, long mj_steps, std::uint64_t seed) {
  const mjModel* m = task.model();
  mjData* d = mj_makeData(m);
  Rng rng(seed);
  long contacts = 0;
  const auto start = Clock::now();
  for (long i = 0; i < mj_steps; ++i) {
    for (int k = 0; k < m->nu; ++k) d->ctrl[k] = 0.01 * rng.normal();
    mj_step(m, d);
    contacts += d->ncon;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  mj_deleteData(d);
  return {static_cast<double>(mj_steps) / seconds, static_cast<double>(contacts) / static_cast<double>(mj_steps)};
}

struct TestspeedFigures {
  std::optional<double> steps_per_s;
  std::string error;
};

TestspeedFigures run_testspeed(const std::string& program, const Task& task, long nstep) {
  TestspeedFigures out;
  const auto file = std::filesystem::temp_directory_path() /
                    ("hipode_bench_env_" + std::to_string(::getpid()) + "_" + task.name() + ".xml");
  std::ofstream(file) << task.model_xml();
  const std::string command = program + " " + file.string() + " " + std::to_string(nstep) + " 1 0.01 2>&1";
  std::string text;
  if (FILE* pipe = ::popen(command.c_str(), "r")) {
    char buffer[512];
    while (std::fgets(buffer, sizeof buffer, pipe)) text += buffer;
    const int status = ::pclose(pipe);
    if (status != 0) out.error = "'" + command + "' exited with status " + std::to_string(status);
  } else {
    out.error = "cannot run '" + command + "'";
  }
  std::filesystem::remove(file);
  std::smatch match;
  static const std::regex steps_line(R"(Steps per second\s*:\s*([0-9.eE+]+))");
  if (std::regex_search(text, match, steps_line)) {
    out.steps_per_s = std::stod(match[1]);
  } else if (out.error.empty()) {
    out.error = "no 'Steps per second' in the output of '" + command + "'";
  }
  return out;
}

struct CollectFigures {
  double transitions_per_s = 0;
  double episodes = 0;
  double mean_episode_return = 0;
};

// `rows` transitions of `policy` recorded as D4RL rows, episodes reset with seed*1000+e.
CollectFigures measure_collection(const std::shared_ptr<const Task>& task, const hipode::actors::Policy& policy,
                                  std::size_t rows, std::uint64_t seed, hipode::data::Dataset* keep = nullptr) {
  hipode::data::Dataset d(hipode::actors::dataset_shape(*task));
  Episode episode(task);
  CollectFigures f;
  double returns = 0;
  const auto start = Clock::now();
  for (std::uint64_t e = 0; d.size() < rows; ++e) {
    const auto stats = hipode::actors::record_episode(episode, seed * 1000 + e, policy, d, int(rows - d.size()));
    returns += stats.episode_return;
    f.episodes += 1;
  }
  f.transitions_per_s = double(d.size()) / std::chrono::duration<double>(Clock::now() - start).count();
  f.mean_episode_return = returns / f.episodes;
  if (keep) *keep = std::move(d);
  return f;
}

// The newest actor file of deploy/behaviour/<task>/ (by name: actor-s<step>.ckpt), or "".
std::string newest_actor(const std::string& task) {
  namespace fs = std::filesystem;
  std::string best;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(std::string(HIPODE_SOURCE_DIR) + "/deploy/behaviour/" + task, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("actor-", 0) == 0 && entry.path().extension() == ".ckpt" && entry.path().string() > best)
      best = entry.path().string();
  }
  return best;
}

std::vector<std::string> split(const std::string& list) {
  std::vector<std::string> parts;
  std::stringstream in(list);
  for (std::string part; std::getline(in, part, ',');)
    if (!part.empty()) parts.push_back(part);
  return parts;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Env steps/s per task beside mujoco-testspeed on the same model, per mj_step."};
  std::string tasks = "hopper,halfcheetah,walker2d";
  long env_steps = 50000;
  long collect_steps = 50000;
  int repeats = 3;
  std::string testspeed = "mujoco-testspeed";
  bool json = false;
  app.add_option("--tasks", tasks, "Comma-separated tasks")->capture_default_str();
  app.add_option("--env-steps", env_steps, "Env steps per run (testspeed runs as many mj_steps)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--repeats", repeats, "Runs per measurement; the best is reported")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--collect-steps", collect_steps, "Transitions per collection run (0: skip collection)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--testspeed", testspeed, "The mujoco-testspeed program")->capture_default_str();
  app.add_flag("--json", json, "Print one JSON object instead of a table");
  CLI11_PARSE(app, argc, argv);

  nlohmann::json report;
  report["env_steps_per_run"] = env_steps;
  report["repeats"] = repeats;
  report["testspeed_command"] = testspeed + " <model.xml> <env_steps x frame_skip> 1 0.01";
  // Timings are only as good as the machine's quiet: record how busy it was.
  if (std::ifstream loadavg("/proc/loadavg"); loadavg) {
    double one_minute = 0;
    loadavg >> one_minute;
    report["load_average_1min_at_start"] = one_minute;
  }
  report["hardware_threads"] = std::thread::hardware_concurrency();
  report["tasks"] = nlohmann::json::object();
  bool all_ok = true;
  for (const std::string& name : split(tasks)) {
    const auto task = Task::make(name);
    const long mj_steps = env_steps * task->facts().frame_skip;
    EnvFigures env;
    RawFigures raw;
    TestspeedFigures ts;
    // Interleave the three so a burst of load elsewhere hits all of them alike.
    for (int r = 0; r < repeats; ++r) {
      const EnvFigures e = measure_env(task, env_steps, 1000 + static_cast<std::uint64_t>(r));
      if (e.mj_steps_per_s > env.mj_steps_per_s) env = e;
      const RawFigures w = measure_raw_mj_step(*task, mj_steps, 7 + static_cast<std::uint64_t>(r));
      if (w.mj_steps_per_s > raw.mj_steps_per_s) raw = w;
      const TestspeedFigures t = run_testspeed(testspeed, *task, mj_steps);
      if (t.steps_per_s && (!ts.steps_per_s || *t.steps_per_s > *ts.steps_per_s)) ts = t;
      if (!t.steps_per_s && ts.error.empty() && !ts.steps_per_s) ts.error = t.error;
    }
    const EnvFigures timed = measure_env(task, env_steps, 999, true);
    nlohmann::json entry;
    entry["frame_skip"] = task->facts().frame_skip;
    entry["env_steps_per_s"] = env.env_steps_per_s;
    entry["env_mj_steps_per_s"] = env.mj_steps_per_s;
    entry["env_episodes_per_run"] = env.episodes;
    entry["env_contacts_per_step"] = env.contacts_per_step;  // ncon after each env step, averaged
    // Share of env time spent inside mj_step (timed run): 1 - share is our own overhead.
    entry["env_time_in_mj_step"] = timed.mj_step_share;
    entry["raw_mj_steps_per_s"] = raw.mj_steps_per_s;
    entry["raw_contacts_per_step"] = raw.contacts_per_step;
    if (ts.steps_per_s) {
      entry["testspeed_steps_per_s"] = *ts.steps_per_s;
      entry["env_vs_testspeed"] = env.mj_steps_per_s / *ts.steps_per_s;
      entry["raw_vs_testspeed"] = raw.mj_steps_per_s / *ts.steps_per_s;
    } else {
      entry["testspeed_steps_per_s"] = nullptr;
      entry["testspeed_error"] = ts.error;
      all_ok = false;
    }
    if (collect_steps > 0) {
      const auto rows = static_cast<std::size_t>(collect_steps);
      CollectFigures random_collect, actor_collect;
      hipode::data::Dataset rows_kept;
      const std::string actor = newest_actor(name);
      for (int r = 0; r < repeats; ++r) {
        const auto random = hipode::actors::make_policy("random", *task, 11 + r, {256, 256}, 1.0f);
        const CollectFigures c = measure_collection(task, random, rows, 21 + r, r == 0 ? &rows_kept : nullptr);
        if (c.transitions_per_s > random_collect.transitions_per_s) random_collect = c;
        if (!actor.empty()) {
          const auto policy = hipode::actors::make_policy("actor:" + actor, *task, 31 + r, {256, 256}, 1.0f, true);
          const CollectFigures a = measure_collection(task, policy, rows, 41 + r);
          if (a.transitions_per_s > actor_collect.transitions_per_s) actor_collect = a;
        }
      }
      entry["collect_random_transitions_per_s"] = random_collect.transitions_per_s;
      entry["collect_random_vs_env"] = random_collect.transitions_per_s / env.env_steps_per_s;
      if (!actor.empty()) {
        entry["collect_actor"] = std::filesystem::path(actor).filename().string();
        entry["collect_actor_transitions_per_s"] = actor_collect.transitions_per_s;
        entry["collect_actor_mean_episode_return"] = actor_collect.mean_episode_return;
      } else {
        entry["collect_actor"] = nullptr;
      }
      // HDF5 write of the random rows (best of R), to a file removed afterwards.
      const std::string tmp = (std::filesystem::temp_directory_path() /
                               ("hipode-bench-env-" + std::to_string(getpid()) + "-" + name + ".hdf5"))
                                  .string();
      double write_s = 1e300;
      for (int r = 0; r < repeats; ++r) {
        const auto start = Clock::now();
        hipode::data::write_d4rl(tmp, rows_kept);
        write_s = std::min(write_s, std::chrono::duration<double>(Clock::now() - start).count());
      }
      entry["hdf5_write_transitions_per_s"] = double(rows_kept.size()) / write_s;
      entry["hdf5_bytes_per_transition"] = double(std::filesystem::file_size(tmp)) / double(rows_kept.size());
      std::filesystem::remove(tmp);
    }
    report["tasks"][name] = entry;
  }

  if (json) {
    std::cout << report.dump(2) << "\n";
  } else {
    std::printf("%-12s %12s %14s %14s %14s %9s %12s\n", "task", "env steps/s", "env mj_step/s", "raw mj_step/s",
                "testspeed/s", "env/ts", "in mj_step");
    for (const auto& [name, e] : report["tasks"].items()) {
      const bool has_ts = !e["testspeed_steps_per_s"].is_null();
      std::printf("%-12s %12.0f %14.0f %14.0f %14.0f %8.1f%% %11.1f%%\n", name.c_str(),
                  e["env_steps_per_s"].get<double>(), e["env_mj_steps_per_s"].get<double>(),
                  e["raw_mj_steps_per_s"].get<double>(), has_ts ? e["testspeed_steps_per_s"].get<double>() : 0.0,
                  has_ts ? 100.0 * e["env_vs_testspeed"].get<double>() : 0.0,
                  100.0 * e["env_time_in_mj_step"].get<double>());
      if (!has_ts) std::printf("  testspeed: %s\n", e["testspeed_error"].get<std::string>().c_str());
    }
    if (collect_steps > 0) {
      std::printf("\ncollection, %ld transitions per run (peer: env steps/s above)\n", collect_steps);
      std::printf("%-12s %16s %8s %16s %-24s %16s %12s\n", "task", "random rows/s", "/env", "actor rows/s",
                  "actor", "hdf5 write rows/s", "bytes/row");
      for (const auto& [name, e] : report["tasks"].items()) {
        const bool has_actor = !e["collect_actor"].is_null();
        std::printf("%-12s %16.0f %7.1f%% %16.0f %-24s %16.0f %12.1f\n", name.c_str(),
                    e["collect_random_transitions_per_s"].get<double>(),
                    100.0 * e["collect_random_vs_env"].get<double>(),
                    has_actor ? e["collect_actor_transitions_per_s"].get<double>() : 0.0,
                    has_actor ? e["collect_actor"].get<std::string>().c_str() : "-",
                    e["hdf5_write_transitions_per_s"].get<double>(), e["hdf5_bytes_per_transition"].get<double>());
      }
    }
  }
  return all_ok ? 0 : 1;
}
