#include "actors/rollout.hpp"

#include <memory>

namespace hipode::actors {

data::DatasetShape dataset_shape(const tasks::Task& task, bool with_infos) {
  data::DatasetShape shape;
  shape.observation_dim = static_cast<std::size_t>(task.observation_dim());
  shape.action_dim = static_cast<std::size_t>(task.action_dim());
  shape.qpos_dim = with_infos ? static_cast<std::size_t>(task.nq()) : 0;
  shape.qvel_dim = with_infos ? static_cast<std::size_t>(task.nv()) : 0;
  return shape;
}

Policy uniform_random_policy(const tasks::Task& task, std::uint64_t seed) {
  auto rng = std::make_shared<tasks::Rng>(seed);
  std::vector<std::pair<double, double>> ranges;
  for (int i = 0; i < task.action_dim(); ++i) ranges.emplace_back(task.ctrl_low(i), task.ctrl_high(i));
  return [rng, ranges](std::span<const double>, std::span<double> action) {
    for (std::size_t i = 0; i < ranges.size(); ++i) action[i] = rng->uniform(ranges[i].first, ranges[i].second);
  };
}

EpisodeStats record_episode(tasks::Episode& episode, std::uint64_t seed, const Policy& policy, data::Dataset& out,
                            int max_steps) {
  const tasks::Task& task = episode.task();
  const data::DatasetShape with = dataset_shape(task, true), without = dataset_shape(task, false);
  if (!(out.shape == with) && !(out.shape == without))
    throw std::invalid_argument("record_episode: dataset shape does not fit task '" + task.name() + "'");
  const bool infos = out.shape.qpos_dim != 0;
  const std::size_t obs_dim = out.shape.observation_dim;
  std::vector<double> action(out.shape.action_dim);
  std::vector<float> action_f32(out.shape.action_dim);
  std::vector<float> observation(obs_dim), next_observation(obs_dim);
  std::vector<double> qpos, qvel;
  EpisodeStats stats;
  episode.reset(seed);
  while (!episode.done() && (max_steps < 0 || stats.length < max_steps)) {
    const auto obs = episode.observation();
    std::copy(obs.begin(), obs.end(), observation.begin());
    if (infos) {
      qpos.assign(episode.qpos().begin(), episode.qpos().end());
      qvel.assign(episode.qvel().begin(), episode.qvel().end());
    }
    policy(obs, action);
    std::copy(action.begin(), action.end(), action_f32.begin());
    const tasks::StepResult r = episode.step(std::span<const float>(action_f32));
    const auto next = episode.observation();
    std::copy(next.begin(), next.end(), next_observation.begin());
    out.append({observation, action_f32, static_cast<float>(r.reward), r.terminated, r.truncated && !r.terminated,
                next_observation, qpos, qvel});
    stats.episode_return += r.reward;
    ++stats.length;
    stats.terminated = r.terminated;
  }
  return stats;
}

data::Dataset record_random_rows(const std::shared_ptr<const tasks::Task>& task, std::size_t rows, std::uint64_t seed,
                           bool with_infos) {
  tasks::Episode episode(task);
  data::Dataset d(dataset_shape(*task, with_infos));
  const Policy policy = uniform_random_policy(*task, seed);
  for (std::uint64_t e = 0; d.size() < rows; ++e)
    record_episode(episode, seed * 1000 + e, policy, d, static_cast<int>(rows - d.size()));
  d.metadata["task"] = task->name();
  d.metadata["policy"] = std::string("uniform random");
  return d;
}

std::optional<double> true_return(tasks::Episode& episode, const Policy& policy, std::span<const float> obs,
                                  int horizon, double discount) {
  const tasks::Task& task = episode.task();
  const tasks::TaskFacts& facts = task.facts();
  std::vector<double> qpos(static_cast<std::size_t>(task.nq())), qvel(static_cast<std::size_t>(task.nv()));
  tasks::state_from_observation(obs, qpos, qvel);
  if (facts.terminate_when_unhealthy && !tasks::is_healthy(facts, qpos, qvel)) return 0.0;
  // reset: the step count back to 0 (no truncation within a horizon <= the limit), no warm start
  // from the previous rollout, and MuJoCo's warning counts cleared.
  episode.reset(0);
  const int warnings_before = tasks::instability_warnings(*episode.data());
  episode.set_state(qpos, qvel);
  if (tasks::instability_warnings(*episode.data()) != warnings_before) return std::nullopt;
  std::vector<double> action(static_cast<std::size_t>(task.action_dim()));
  double total = 0, weight = 1;
  for (int t = 0; t < horizon && !episode.done(); ++t) {
    policy(episode.observation(), action);
    const tasks::StepResult step = episode.step(std::span<const double>(action));
    if (tasks::instability_warnings(*episode.data()) != warnings_before) return std::nullopt;
    total += weight * step.reward;
    weight *= discount;
    if (step.terminated) break;
  }
  return total;
}

}  // namespace hipode::actors
