#include "learn/critic_probe.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include "actors/rollout.hpp"
#include "data/d4rl_hdf5.hpp"
#include "nn/checkpoint.hpp"
#include "nn/learners/td3_bc.hpp"
#include "stats/statistics.hpp"
#include "tasks/task.hpp"

namespace hipode::learn {

namespace fs = std::filesystem;

nlohmann::json CriticProbeReport::to_json() const {
  nlohmann::json j{{"run", run_dir}, {"algo", algo}, {"task", task}, {"step", step}, {"steps", steps}};
  j["files"] = nlohmann::json::array();
  for (const auto& f : files)
    j["files"].push_back({{"file", f.file},
                          {"rows", f.rows},
                          {"q_data_action", f.q_data_action},
                          {"q_policy_action", f.q_policy_action}});
  if (truth)
    j["truth"] = {{"file", truth->file},
                  {"states", truth->states},
                  {"unstable", truth->unstable},
                  {"discount", truth->discount},
                  {"horizon", truth->horizon},
                  {"q_policy_action", truth->q_policy_action},
                  {"true_return", truth->true_return},
                  {"error", truth->error},
                  {"error_standard_error", truth->error_standard_error},
                  {"smoothed_return", truth->smoothed_return},
                  {"smoothed_error", truth->smoothed_error},
                  {"smoothed_error_standard_error", truth->smoothed_error_standard_error}};
  return j;
}

namespace {

nlohmann::json read_config(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot read it (is the folder a hipode-learn run folder?)");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw std::runtime_error(path.string() + ": not JSON");
  return j;
}

// A file of the run's dimensions, or an error naming it.
data::Dataset read_rows(const std::string& path, int obs_dim, int act_dim) {
  data::ReadOptions read;
  read.expected_observation_dim = std::size_t(obs_dim);
  read.expected_action_dim = std::size_t(act_dim);
  return data::read_d4rl(path, read);
}

// The mean of Q1 over `rows` evenly spaced rows of `d` (the file `path`), with the file's and the
// policy's actions.
CriticProbeFile probe_file(nn::Td3Bc& learner, const data::Dataset& d, const std::string& path, int obs_dim,
                           int act_dim, std::size_t max_rows) {
  CriticProbeFile out;
  out.file = path;
  out.rows = std::min(max_rows, d.size());
  if (out.rows == 0) throw std::runtime_error(path + ": no rows to probe");
  constexpr std::size_t kChunk = 4096;
  nn::Matrix obs, actions, pi, q;
  double sum_data = 0, sum_policy = 0;
  for (std::size_t begin = 0; begin < out.rows; begin += kChunk) {
    const std::size_t n = std::min(kChunk, out.rows - begin);
    obs.resize(obs_dim, Eigen::Index(n));
    actions.resize(act_dim, Eigen::Index(n));
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t row = (begin + k) * d.size() / out.rows;  // evenly spaced over the file
      for (int i = 0; i < obs_dim; ++i) obs(i, Eigen::Index(k)) = d.observations[row * std::size_t(obs_dim) + std::size_t(i)];
      for (int i = 0; i < act_dim; ++i) actions(i, Eigen::Index(k)) = d.actions[row * std::size_t(act_dim) + std::size_t(i)];
    }
    learner.q_values(obs, actions, q);
    sum_data += q.row(0).cast<double>().sum();
    learner.act(obs, pi);
    learner.q_values(obs, pi, q);
    sum_policy += q.row(0).cast<double>().sum();
  }
  out.q_data_action = sum_data / double(out.rows);
  out.q_policy_action = sum_policy / double(out.rows);
  return out;
}

// Mean and standard error of the mean.
std::pair<double, double> mean_and_error(const std::vector<double>& x) {
  return {stats::mean(x), stats::sample_std(x) / std::sqrt(double(x.size()))};
}

// Q1(s, pi(s)) and the true discounted returns of pi, plain and smoothed, from `states` evenly
// spaced rows of `d` (the file `path`).
CriticTruth probe_truth(nn::Td3Bc& learner, const std::string& task_name, const data::Dataset& d,
                        const std::string& path, int obs_dim, int act_dim, std::size_t states, int horizon) {
  if (d.size() == 0) throw std::runtime_error(path + ": no rows to roll out from");
  const auto task = tasks::Task::make(task_name);
  if (task->observation_dim() != obs_dim || task->action_dim() != act_dim)
    throw std::runtime_error("task " + task_name + " has other dimensions than the run (" + std::to_string(obs_dim) +
                             ", " + std::to_string(act_dim) + ")");
  const nn::Td3BcConfig& c = learner.config();
  const float noise_std = c.policy_noise * c.max_action, noise_clip = c.noise_clip * c.max_action;
  tasks::Episode episode(task);
  nn::Matrix obs(obs_dim, 1), action, q;
  nn::Rng noise(0x70726f6265ull);  // "probe": reseeded per state below, so each state's noise is its own
  bool smoothed = false;
  int calls = 0;
  const actors::Policy policy = [&](std::span<const double> o, std::span<double> a) {
    for (int i = 0; i < obs_dim; ++i) obs(i, 0) = static_cast<float>(o[std::size_t(i)]);
    learner.act(obs, action);
    const bool noisy = smoothed && calls++ > 0;  // the first action is pi(s), as in Q1(s, pi(s))
    for (int i = 0; i < act_dim; ++i) {
      float x = action(i, 0);
      if (noisy) x = std::clamp(x + std::clamp(noise_std * noise.normal(), -noise_clip, noise_clip), -c.max_action,
                                c.max_action);
      a[std::size_t(i)] = x;
    }
  };
  CriticTruth t;
  t.file = path;
  t.discount = c.discount;
  t.horizon = horizon;
  std::vector<double> q_values, returns, smoothed_returns, plain, noisy;
  const std::size_t n = std::min(states, d.size());
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t row = k * d.size() / n;
    const std::span<const float> s = d.observation(row);
    smoothed = false;
    const std::optional<double> g = actors::true_return(episode, policy, s, horizon, c.discount);
    smoothed = true;
    calls = 0;
    noise = nn::Rng(0x70726f6265ull + row);
    const std::optional<double> g_smoothed = actors::true_return(episode, policy, s, horizon, c.discount);
    if (!g || !g_smoothed) {
      ++t.unstable;
      continue;
    }
    for (int i = 0; i < obs_dim; ++i) obs(i, 0) = s[std::size_t(i)];
    learner.act(obs, action);
    learner.q_values(obs, action, q);
    q_values.push_back(q(0, 0));
    returns.push_back(*g);
    smoothed_returns.push_back(*g_smoothed);
    plain.push_back(double(q(0, 0)) - *g);
    noisy.push_back(double(q(0, 0)) - *g_smoothed);
  }
  t.states = q_values.size();
  if (t.states == 0) throw std::runtime_error(path + ": no state could be rolled out (all unstable)");
  t.q_policy_action = mean_and_error(q_values).first;
  std::tie(t.error, t.error_standard_error) = mean_and_error(plain);
  std::tie(t.smoothed_error, t.smoothed_error_standard_error) = mean_and_error(noisy);
  t.true_return = mean_and_error(returns).first;
  t.smoothed_return = mean_and_error(smoothed_returns).first;
  return t;
}

// probe_critic, but for what a config.json of the wrong types throws.
CriticProbeReport probe_run(const fs::path& run_dir, const CriticProbeOptions& options) {
  const fs::path config_path = run_dir / "config.json", checkpoint_path = run_dir / "checkpoint.ckpt";
  const nlohmann::json config = read_config(config_path);
  CriticProbeReport report;
  report.run_dir = run_dir.string();
  report.algo = config.value("algo", std::string());
  report.task = config.value("task", std::string());
  report.steps = config.value("steps", std::int64_t(0));
  if (report.algo != "td3bc")
    throw std::runtime_error(config_path.string() + ": algorithm '" + report.algo +
                             "'; the probe reads TD3+BC critics only");
  const int obs_dim = config.value("obs_dim", 0), act_dim = config.value("action_dim", 0);
  if (obs_dim <= 0 || act_dim <= 0) throw std::runtime_error(config_path.string() + ": no obs_dim or action_dim");
  if (!fs::exists(checkpoint_path))
    throw std::runtime_error(checkpoint_path.string() + ": missing (has the run trained past its first checkpoint?)");
  nn::Td3BcConfig td3bc;  // the networks' shapes from the run; the rest only matters for training
  const nlohmann::json algorithm = config.value("algorithm_config", nlohmann::json::object());
  td3bc.actor_hidden = algorithm.value("actor_hidden", td3bc.actor_hidden);
  td3bc.critic_hidden = algorithm.value("critic_hidden", td3bc.critic_hidden);
  td3bc.max_action = algorithm.value("max_action", td3bc.max_action);
  td3bc.discount = algorithm.value("discount", td3bc.discount);  // and what the truth compares with
  td3bc.policy_noise = algorithm.value("policy_noise", td3bc.policy_noise);
  td3bc.noise_clip = algorithm.value("noise_clip", td3bc.noise_clip);
  nn::Td3Bc learner(td3bc, obs_dim, act_dim, nn::StateNormalizer::identity(obs_dim));
  const nn::CheckpointReader reader(checkpoint_path.string());
  learner.load_from(reader, "learner.");  // the normalizer too
  report.step = reader.read_int("run.step");

  std::vector<std::string> files = options.files;
  if (files.empty()) {
    const std::string real = config.value("real_file", std::string());
    if (real.empty()) throw std::runtime_error(config_path.string() + ": no real_file; name the files to probe");
    files.push_back(real);
    for (const auto& f : config.value("synthetic_files", std::vector<std::string>())) files.push_back(f);
  }
  if (options.true_states > 0 && options.horizon <= 0)
    throw std::invalid_argument("critic probe: the horizon must be positive");
  for (std::size_t k = 0; k < files.size(); ++k) {
    const data::Dataset d = read_rows(files[k], obs_dim, act_dim);  // each file read once
    report.files.push_back(probe_file(learner, d, files[k], obs_dim, act_dim, options.max_rows));
    if (k == 0 && options.true_states > 0)
      report.truth = probe_truth(learner, report.task, d, files[k], obs_dim, act_dim, options.true_states,
                                 options.horizon);
  }
  return report;
}

}  // namespace

CriticProbeReport probe_critic(const fs::path& run_dir, const CriticProbeOptions& options) {
  try {
    return probe_run(run_dir, options);
  } catch (const nlohmann::json::exception& e) {
    // A field of config.json of another type than hipode-learn writes.
    throw std::runtime_error((run_dir / "config.json").string() + ": " + e.what());
  }
}

}  // namespace hipode::learn
