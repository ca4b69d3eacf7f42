#include "behaviour_run.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <utility>
#include <vector>

#include "plot/plot.hpp"

namespace hipode::behaviour {

namespace fs = std::filesystem;

namespace {

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

// Rewrites a JSONL file keeping only the lines whose "step" is at most `step`: after a
// resume, evaluations logged past the checkpoint are run again and must not appear twice.
void truncate_log_after(const fs::path& file, std::int64_t step, const char* key) {
  if (!fs::exists(file)) return;
  std::ifstream in(file);
  std::ostringstream kept;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded() && j.contains(key) && j[key].get<std::int64_t>() <= step) kept << line << '\n';
  }
  in.close();
  std::ofstream(file, std::ios::trunc) << kept.str();
}

// The same for the CSV index of actor files (first column: step).
void truncate_index_after(const fs::path& file, std::int64_t step) {
  if (!fs::exists(file)) return;
  std::ifstream in(file);
  std::ostringstream kept;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (header || std::stoll(line.substr(0, line.find(','))) <= step) kept << line << '\n';
    header = false;
  }
  in.close();
  std::ofstream(file, std::ios::trunc) << kept.str();
}

// returns.png: every evaluation in the actor index (step, mean return) beside D4RL's random and
// expert reference returns of the task, redrawn after each evaluation and on resume.
void write_returns_chart(const fs::path& png, const fs::path& index, const tasks::Task& task) {
  plot::Series eval{"evaluation (deterministic, mean of the episodes)", {}, {}};
  std::ifstream in(index);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string step, mean;
    if (std::getline(fields, step, ',') && std::getline(fields, mean, ',')) {
      eval.x.push_back(std::stod(step));
      eval.y.push_back(std::stod(mean));
    }
  }
  if (eval.x.empty()) return;
  const auto refs = tasks::d4rl_reference_returns(task.facts().id);
  const double first = eval.x.front(), last = eval.x.back();
  const plot::Series expert{"D4RL expert reference", {first, last}, {refs.expert, refs.expert}};
  const plot::Series random{"D4RL random reference", {first, last}, {refs.random, refs.random}};
  plot::line_chart(png.string(), {eval, expert, random},
                   {task.name() + ": SAC behaviour policy", "environment steps", "episode return"});
}

// A chart is not worth stopping the run for: a failure is logged and training goes on.
void redraw_returns_chart(const fs::path& dir, const fs::path& index, const tasks::Task& task) {
  try {
    write_returns_chart(dir / "returns.png", index, task);
  } catch (const std::exception& e) {
    std::cerr << now_utc() << " returns.png not written: " << e.what() << "\n";
  }
}

double mean_of_last(const std::vector<float>& v, std::size_t n) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(n, v.size());
  double s = 0;
  for (std::size_t i = v.size() - k; i < v.size(); ++i) s += v[i];
  return s / static_cast<double>(k);
}

BehaviourConfig completed(BehaviourConfig config) {
  config.online.sac.critic_hidden = config.online.sac.actor_hidden;
  config.online.sac.seed = config.seed;
  return config;
}

}  // namespace

BehaviourRun::BehaviourRun(BehaviourConfig config)
    : config_(completed(std::move(config))),
      task_(tasks::Task::make(config_.task)),
      checkpoint_(config_.out / "checkpoint.ckpt"),
      metrics_(config_.out / "metrics.jsonl"),
      index_(config_.out / "actors" / "index.csv"),
      train_episode_(task_),
      eval_episode_(task_),
      train_env_(train_episode_),
      eval_env_(eval_episode_),
      trainer_(config_.online, train_env_) {
  for (int i = 0; i < task_->action_dim(); ++i)
    if (task_->ctrl_low(i) != -1.0 || task_->ctrl_high(i) != 1.0)
      throw std::runtime_error("task " + config_.task + ": actuator " + std::to_string(i) +
                               " range is not [-1, 1], which the policy's max_action assumes");
  const fs::path& dir = config_.out;
  fs::create_directories(dir / "actors");
  const fs::path run_file = dir / "run.json";
  const nlohmann::json run = {{"task", task_->name()},
                              {"seed", config_.seed},
                              {"hidden", config_.online.sac.actor_hidden},
                              {"batch", config_.online.batch_size},
                              {"replay", config_.online.replay_capacity},
                              {"start_steps", config_.online.start_steps},
                              {"update_after", config_.online.update_after},
                              {"eval_every", config_.eval_every},
                              {"eval_episodes", config_.eval_episodes}};
  if (fs::exists(run_file)) {
    std::ifstream in(run_file);
    const auto stored = nlohmann::json::parse(in, nullptr, false);
    if (stored.is_discarded() || stored != run)
      throw BehaviourRunError(run_file.string() + " describes another run:\n  " +
                              (stored.is_discarded() ? std::string("(unreadable)") : stored.dump()) +
                              "\nthis one is\n  " + run.dump() + "\nuse another --out, or the same options to resume");
  } else {
    std::ofstream(run_file) << run.dump(2) << '\n';
  }
  if (fs::exists(checkpoint_)) {
    try {
      trainer_.load(checkpoint_.string());
    } catch (const nn::CheckpointError& e) {
      throw BehaviourRunError(std::string("cannot resume: ") + e.what() + "\n(move the file away to start this run over)");
    }
    truncate_log_after(metrics_, trainer_.env_steps(), "step");
    truncate_index_after(index_, trainer_.env_steps());
    redraw_returns_chart(dir, index_, *task_);  // also for runs made before the chart existed
    std::cerr << now_utc() << " resumed " << checkpoint_.string() << " at step " << trainer_.env_steps() << " ("
              << trainer_.episodes_started() << " episodes)\n";
  } else {
    std::ofstream(index_) << "step,return_mean,return_std,length_mean,file\n";
    std::cerr << now_utc() << " new run in " << dir.string() << ": " << run.dump() << '\n';
  }
}

void BehaviourRun::save_checkpoint() {
  const auto t0 = std::chrono::steady_clock::now();
  trainer_.save(checkpoint_.string());
  std::cerr << now_utc() << " checkpoint at step " << trainer_.env_steps() << " ("
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s, "
            << fs::file_size(checkpoint_) / 1e6 << " MB)\n";
}

void BehaviourRun::evaluate(double rate) {
  const std::int64_t t = trainer_.env_steps();
  const nn::EvalResult eval = nn::evaluate_policy(trainer_.learner(), eval_env_, config_.eval_episodes, config_.seed);
  char name[64];
  std::snprintf(name, sizeof name, "actor-s%08lld.ckpt", static_cast<long long>(t));
  nn::save_policy_file((config_.out / "actors" / name).string(), trainer_.learner(),
                       {t, eval.return_mean, eval.return_std, eval.episodes});
  std::ofstream(index_, std::ios::app) << t << ',' << eval.return_mean << ',' << eval.return_std << ','
                                       << eval.length_mean << ',' << name << '\n';
  redraw_returns_chart(config_.out, index_, *task_);
  const nn::Metrics& m = trainer_.last_update();
  auto metric = [&](const char* key) { return m.value_or(key, 0.0); };
  const nlohmann::json line = {{"step", t},
                               {"time", now_utc()},
                               {"episodes", trainer_.episodes_started()},
                               {"eval_return_mean", eval.return_mean},
                               {"eval_return_std", eval.return_std},
                               {"eval_length_mean", eval.length_mean},
                               {"train_return_last10", mean_of_last(trainer_.episode_returns(), 10)},
                               {"alpha", metric("alpha")},
                               {"q1_loss", metric("q1_loss")},
                               {"q1_mean", metric("q1_mean")},
                               {"policy_loss", metric("policy_loss")},
                               {"log_pi", metric("log_pi")},
                               {"env_steps_per_s", rate},
                               {"actor", std::string("actors/") + name}};
  std::ofstream(metrics_, std::ios::app) << line.dump() << '\n';
  std::fprintf(stderr, "%s step %lld  eval %.1f +- %.1f (len %.0f)  train(last10) %.1f  alpha %.3f  %.0f steps/s\n",
               now_utc().c_str(), static_cast<long long>(t), eval.return_mean, eval.return_std, eval.length_mean,
               mean_of_last(trainer_.episode_returns(), 10), metric("alpha"), rate);
}

bool BehaviourRun::run(const std::atomic<bool>& stop) {
  using clock = std::chrono::steady_clock;
  auto last_time = clock::now();
  std::int64_t last_steps = trainer_.env_steps();
  while (trainer_.env_steps() < config_.steps) {
    trainer_.step();
    const std::int64_t t = trainer_.env_steps();
    if (t % config_.eval_every == 0 || t == config_.steps) {
      const double seconds = std::chrono::duration<double>(clock::now() - last_time).count();
      evaluate(static_cast<double>(t - last_steps) / seconds);
      last_time = clock::now();  // the evaluation is not counted in the training rate
      last_steps = t;
    }
    if (t % config_.checkpoint_every == 0 || t == config_.steps) save_checkpoint();
    if (stop) {
      save_checkpoint();
      std::cerr << now_utc() << " interrupted at step " << t << "; run again with the same options to resume\n";
      return false;
    }
  }
  std::cerr << now_utc() << " done: " << trainer_.env_steps() << " steps\n";
  return true;
}

}  // namespace hipode::behaviour
