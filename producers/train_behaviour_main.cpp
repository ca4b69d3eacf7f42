// hipode-train-behaviour: trains a behaviour policy online with SAC (common/nn/learners/sac.hpp)
// in Hopper, HalfCheetah or Walker2d, as D4RL made its datasets' policies.
//
// Run folder (--out):
//   run.json          task, seed and sizes of the run (a resume must match them)
//   checkpoint.ckpt   everything (networks, Adam, replay, RNGs, episode in progress), rewritten
//                     every --checkpoint-every steps and on SIGINT/SIGTERM; a run started
//                     again with the same --out resumes from it, bit for bit
//   metrics.jsonl     one line per evaluation
//   returns.png       the evaluations so far beside D4RL's reference returns (after each, and on resume)
//   actors/actor-s<step>.ckpt + actors/index.csv
//                     the actor alone at each evaluation (hipode-collect --policy actor:<file>)
// Exit code: 0 done, 1 bad arguments or checkpoint, 2 other error, 4 interrupted (checkpointed).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "nn/learners/sac.hpp"
#include "plot/plot.hpp"
#include "runtime/process_setup.hpp"
#include "tasks/task.hpp"

using namespace hipode;
namespace fs = std::filesystem;

namespace {

const std::atomic<bool>& g_stop = runtime::stop_requested();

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

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Train a behaviour policy online with SAC (automatic entropy tuning) in a MuJoCo task, evaluate it\n"
      "along the way and checkpoint everything; started again with the same --out it resumes exactly."};
  std::string task_name = "hopper", out;
  std::int64_t steps = 1'000'000, eval_every = 5000, checkpoint_every = 20000;
  std::uint64_t seed = 0;
  int eval_episodes = 10;
  nn::SacOnlineConfig config;
  app.add_option("--task", task_name, "hopper, halfcheetah or walker2d")
      ->check(CLI::IsMember({"hopper", "halfcheetah", "walker2d"}))
      ->capture_default_str();
  app.add_option("--out,-o", out, "run folder (created; resumed from if it holds a checkpoint)")->required();
  app.add_option("--steps", steps, "train until this many environment steps in total")
      ->check(CLI::Range(std::int64_t(1), std::int64_t(1) << 40))
      ->capture_default_str();
  app.add_option("--seed", seed, "seed of network init, exploration, batches and episode resets")->capture_default_str();
  app.add_option("--eval-every", eval_every, "evaluate (and save the actor) every N environment steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--eval-episodes", eval_episodes, "deterministic episodes per evaluation")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--checkpoint-every", checkpoint_every, "write the full checkpoint every N environment steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--start-steps", config.start_steps, "uniform random actions for the first N steps")
      ->capture_default_str();
  app.add_option("--update-after", config.update_after, "first gradient step after N environment steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--batch", config.batch_size, "batch size")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--replay", config.replay_capacity, "replay capacity (transitions)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--hidden", config.sac.actor_hidden, "hidden layer sizes of actor and critics")
      ->delimiter(',')
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  config.sac.critic_hidden = config.sac.actor_hidden;
  config.sac.seed = seed;

  try {
    const auto task = tasks::Task::make(task_name);
    for (int i = 0; i < task->action_dim(); ++i)
      if (task->ctrl_low(i) != -1.0 || task->ctrl_high(i) != 1.0)
        throw std::runtime_error("task " + task_name + ": actuator " + std::to_string(i) +
                                 " range is not [-1, 1], which the policy's max_action assumes");
    const fs::path dir(out);
    fs::create_directories(dir / "actors");
    const fs::path checkpoint = dir / "checkpoint.ckpt", metrics = dir / "metrics.jsonl",
                   index = dir / "actors" / "index.csv", run_file = dir / "run.json";

    const nlohmann::json run = {{"task", task->name()},
                                {"seed", seed},
                                {"hidden", config.sac.actor_hidden},
                                {"batch", config.batch_size},
                                {"replay", config.replay_capacity},
                                {"start_steps", config.start_steps},
                                {"update_after", config.update_after},
                                {"eval_every", eval_every},
                                {"eval_episodes", eval_episodes}};
    if (fs::exists(run_file)) {
      std::ifstream in(run_file);
      const auto stored = nlohmann::json::parse(in, nullptr, false);
      if (stored.is_discarded() || stored != run) {
        std::cerr << "error: " << run_file.string() << " describes another run:\n  "
                  << (stored.is_discarded() ? std::string("(unreadable)") : stored.dump()) << "\nthis one is\n  "
                  << run.dump() << "\nuse another --out, or the same options to resume\n";
        return 1;
      }
    } else {
      std::ofstream(run_file) << run.dump(2) << '\n';
    }

    tasks::Episode train_episode(task), eval_episode(task);
    nn::EpisodeEnv<tasks::Episode> train_env(train_episode), eval_env(eval_episode);
    nn::SacOnlineTrainer trainer(config, train_env);
    if (fs::exists(checkpoint)) {
      try {
        trainer.load(checkpoint.string());
      } catch (const nn::CheckpointError& e) {
        std::cerr << "error: cannot resume: " << e.what()
                  << "\n(move the file away to start this run over)\n";
        return 1;
      }
      truncate_log_after(metrics, trainer.env_steps(), "step");
      truncate_index_after(index, trainer.env_steps());
      redraw_returns_chart(dir, index, *task);  // also for runs made before the chart existed
      std::cerr << now_utc() << " resumed " << checkpoint.string() << " at step " << trainer.env_steps() << " ("
                << trainer.episodes_started() << " episodes)\n";
    } else {
      std::ofstream(index) << "step,return_mean,return_std,length_mean,file\n";
      std::cerr << now_utc() << " new run in " << dir.string() << ": " << run.dump() << '\n';
    }
    runtime::stop_on_signals();

    using clock = std::chrono::steady_clock;
    auto last_time = clock::now();
    std::int64_t last_steps = trainer.env_steps();
    auto save_checkpoint = [&] {
      const auto t0 = clock::now();
      trainer.save(checkpoint.string());
      std::cerr << now_utc() << " checkpoint at step " << trainer.env_steps() << " ("
                << std::chrono::duration<double>(clock::now() - t0).count() << " s, "
                << fs::file_size(checkpoint) / 1e6 << " MB)\n";
    };

    while (trainer.env_steps() < steps) {
      trainer.step();
      const std::int64_t t = trainer.env_steps();
      const bool eval_due = t % eval_every == 0 || t == steps;
      if (eval_due) {
        const auto now = clock::now();
        const double seconds = std::chrono::duration<double>(now - last_time).count();
        const double rate = static_cast<double>(t - last_steps) / seconds;
        const nn::EvalResult eval = nn::evaluate_policy(trainer.learner(), eval_env, eval_episodes, seed);
        char name[64];
        std::snprintf(name, sizeof name, "actor-s%08lld.ckpt", static_cast<long long>(t));
        nn::save_policy_file((dir / "actors" / name).string(), trainer.learner(),
                             {t, eval.return_mean, eval.return_std, eval.episodes});
        std::ofstream(index, std::ios::app) << t << ',' << eval.return_mean << ',' << eval.return_std << ','
                                            << eval.length_mean << ',' << name << '\n';
        redraw_returns_chart(dir, index, *task);
        const nn::Metrics& m = trainer.last_update();
        auto metric = [&](const char* key) { return m.value_or(key, 0.0); };
        const nlohmann::json line = {{"step", t},
                                     {"time", now_utc()},
                                     {"episodes", trainer.episodes_started()},
                                     {"eval_return_mean", eval.return_mean},
                                     {"eval_return_std", eval.return_std},
                                     {"eval_length_mean", eval.length_mean},
                                     {"train_return_last10", mean_of_last(trainer.episode_returns(), 10)},
                                     {"alpha", metric("alpha")},
                                     {"q1_loss", metric("q1_loss")},
                                     {"q1_mean", metric("q1_mean")},
                                     {"policy_loss", metric("policy_loss")},
                                     {"log_pi", metric("log_pi")},
                                     {"env_steps_per_s", rate},
                                     {"actor", std::string("actors/") + name}};
        std::ofstream(metrics, std::ios::app) << line.dump() << '\n';
        std::fprintf(stderr, "%s step %lld  eval %.1f +- %.1f (len %.0f)  train(last10) %.1f  alpha %.3f  %.0f steps/s\n",
                     now_utc().c_str(), static_cast<long long>(t), eval.return_mean, eval.return_std,
                     eval.length_mean, mean_of_last(trainer.episode_returns(), 10), metric("alpha"), rate);
        last_time = clock::now();  // the evaluation is not counted in the training rate
        last_steps = t;
      }
      if (t % checkpoint_every == 0 || t == steps) save_checkpoint();
      if (g_stop) {
        save_checkpoint();
        std::cerr << now_utc() << " interrupted at step " << t << "; run again with the same options to resume\n";
        return 4;
      }
    }
    std::cerr << now_utc() << " done: " << trainer.env_steps() << " steps\n";
    return 0;
  } catch (const nn::CheckpointError& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 2;
  }
}
