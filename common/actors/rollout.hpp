#pragma once
// Episodes of a task recorded as D4RL rows (target hipode::actors: above data, tasks and nn).
// Row i: observations[i] (f32), actions[i] (the f32 action the env executed, so the file
// reproduces the step exactly), rewards[i], terminals[i] = terminated, timeouts[i] = truncated and
// not terminated, next_observations[i] (the true next observation, also on time-outs),
// infos/qpos[i], infos/qvel[i] = the state at observations[i].

#include <functional>
#include <optional>

#include "data/dataset.hpp"
#include "tasks/task.hpp"

namespace hipode::actors {

// Fills action (act) for observation (obs).
using Policy = std::function<void(std::span<const double> observation, std::span<double> action)>;

struct EpisodeStats {
  double episode_return = 0;
  int length = 0;
  bool terminated = false;
};

data::DatasetShape dataset_shape(const tasks::Task& task, bool with_infos = true);

// Uniform actions in the control range (D4RL's "random" behaviour policy), seeded.
Policy uniform_random_policy(const tasks::Task& task, std::uint64_t seed);

// Runs episode from reset(seed) to its end (or max_steps), appending its rows to out, whose shape
// must be dataset_shape(task, with or without infos).
EpisodeStats record_episode(tasks::Episode& episode, std::uint64_t seed, const Policy& policy, data::Dataset& out,
                            int max_steps = -1);

// `rows` transitions of uniform-random episodes (episode e resets with seed * 1000 + e); the last
// episode is cut off there, with no flag, as D4RL's files end. Metadata: task, policy. For tests
// and benchmarks that need a small real dataset.
data::Dataset record_random_rows(const std::shared_ptr<const tasks::Task>& task, std::size_t rows, std::uint64_t seed,
                           bool with_infos = true);

// The discounted return of `policy` from the state of observation `obs` over `horizon` steps (0
// where the state is already unhealthy, the sum up to a termination); nullopt when MuJoCo finds a
// state unstable. `episode` is reset and then set to the state, so earlier rollouts change nothing.
// What a value function of the policy estimates (hipode-value-check, hipode-critic-probe).
std::optional<double> true_return(tasks::Episode& episode, const Policy& policy, std::span<const float> obs,
                                  int horizon, double discount);

}  // namespace hipode::actors
