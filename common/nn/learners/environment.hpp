// The environment side of learning, for every learner: the interface an environment offers the
// online loop (reset by seed, step), its adapter for a task episode, and the evaluation of a
// policy in it. Apart from SAC (sac.hpp), so an offline learner evaluates without it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "nn/learners/evaluation_seed.hpp"  // evaluation_seed(), with which evaluate_policy resets
#include "nn/learners/learner.hpp"

namespace hipode::nn {

struct EnvStep {
  float reward = 0;
  bool terminated = false;  // no bootstrap (D4RL terminals)
  bool truncated = false;   // step limit: bootstrap through it (D4RL timeouts)
};

// What the online loop needs: reset by seed and step, both deterministic. Resuming replays
// the episode in progress from its reset seed and the stored actions, so it relies on that.
class OnlineEnv {
 public:
  virtual ~OnlineEnv() = default;
  virtual int obs_dim() const = 0;
  virtual int act_dim() const = 0;
  virtual void reset(std::uint64_t seed, std::span<float> obs) = 0;
  virtual EnvStep step(std::span<const float> action, std::span<float> next_obs) = 0;
};

// Adapter for hipode::tasks::Episode (a template so hipode_learners does not link MuJoCo).
template <class Episode>
class EpisodeEnv final : public OnlineEnv {
 public:
  explicit EpisodeEnv(Episode& episode) : episode_(episode) {}
  int obs_dim() const override { return episode_.task().observation_dim(); }
  int act_dim() const override { return episode_.task().action_dim(); }
  void reset(std::uint64_t seed, std::span<float> obs) override {
    episode_.reset(seed);
    copy_observation(obs);
  }
  EnvStep step(std::span<const float> action, std::span<float> next_obs) override {
    const auto result = episode_.step(action);
    copy_observation(next_obs);
    return {static_cast<float>(result.reward), result.terminated, result.truncated};
  }

 private:
  void copy_observation(std::span<float> out) const {
    const auto o = episode_.observation();
    for (std::size_t i = 0; i < o.size(); ++i) out[i] = static_cast<float>(o[i]);
  }
  Episode& episode_;
};

struct EvalResult {
  double return_mean = 0, return_std = 0;  // population std over episodes
  double length_mean = 0;
  int episodes = 0;
};

// Deterministic actions, episode i reset with evaluation_seed(seed, i): every evaluation of a
// run starts from the same states, so returns are comparable along training.
// Any learner: its act() is the deterministic evaluation action.
EvalResult evaluate_policy(Learner& policy, OnlineEnv& env, int episodes, std::uint64_t seed);

}  // namespace hipode::nn
