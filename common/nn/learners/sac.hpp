// SAC (Haarnoja et al., 2018, "Soft Actor-Critic Algorithms and Applications"), the online
// learner D4RL trained its behaviour policies with, and the online loop around it.
//
//   Sac               one gradient step on a batch (twin critics, tanh-Gaussian policy,
//                     automatic entropy tuning), following rlkit's SACTrainer;
//   SacOnlineTrainer  acts in an environment, fills a replay ring, updates the learner, and
//                     checkpoints ALL of it (networks, optimizers, replay, RNGs, episode in
//                     progress) so a resumed run continues bit for bit;
//   policy files      the actor alone (small): written at each evaluation so "medium" and
//                     "expert" policies can be picked later. They hold the deterministic
//                     actor in DeterministicActor's layout ("actor.values" + "normalizer",
//                     what hipode-collect --policy actor:<file> reads) and the log-std head.
//
// Defaults are the paper's (Table 1) and the reference implementations' (rlkit, Spinning Up):
// 256x256 nets, Adam 3e-4 for actor, critics and temperature, batch 256, replay 1e6,
// discount 0.99, tau 0.005, target entropy -|A|, 10k steps of uniform random actions first,
// one gradient step per environment step.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "nn/learners/environment.hpp"
#include "nn/learners/learner.hpp"
#include "nn/models.hpp"

namespace hipode::nn {

// ---- Configuration ---------------------------------------------------------------------

struct SacConfig {
  float discount = 0.99f;               // gamma
  float tau = 0.005f;                   // target smoothing coefficient (Polyak), every step
  float actor_lr = 3e-4f;               // Adam learning rates
  float critic_lr = 3e-4f;
  float alpha_lr = 3e-4f;               // temperature
  bool automatic_entropy_tuning = true;
  float initial_log_alpha = 0.0f;       // alpha = 1 at the start (rlkit, CleanRL)
  float fixed_alpha = 0.2f;             // used only without automatic tuning
  float target_entropy = 0.0f;          // 0 means -act_dim (the paper's heuristic)
  float max_action = 1.0f;              // actions in [-max_action, max_action]
  // The paper's log-std clamp; no offset (CQL's -1 offset is not SAC's).
  float log_std_min = -20.0f;
  float log_std_max = 2.0f;
  std::vector<int> actor_hidden = {256, 256};
  std::vector<int> critic_hidden = {256, 256};
  std::uint64_t seed = 0;               // network init and the learner's own noise
};

struct SacOnlineConfig {
  SacConfig sac;
  int batch_size = 256;
  std::size_t replay_capacity = 1'000'000;
  std::int64_t start_steps = 10'000;    // uniform random actions for the first start_steps
  std::int64_t update_after = 1'000;    // no gradient step before this many env steps (Spinning Up)
  int updates_per_step = 1;             // gradient steps per env step
};

// ---- The learner -------------------------------------------------------------------------

// The two policy samples of one step (standard normal, act x B); train_step(batch) draws
// them from the learner's Rng, passing them replays a step exactly.
struct SacNoise {
  Matrix policy;       // a ~ pi(s) for the policy and temperature losses
  Matrix next_policy;  // a' ~ pi(s') for the soft TD target
};

class Sac final : public Learner {
 public:
  Sac(const SacConfig& config, int obs_dim, int act_dim);

  const char* name() const override { return "sac"; }
  Metrics train_step(const Batch& batch) override;
  Metrics train_step(const Batch& batch, const SacNoise& noise);
  // Deterministic (evaluation) action max_action * tanh(mean(s)); states are not normalized
  // (online SAC uses raw observations, normalizer() is the identity).
  void act(ConstMatrixRef raw_obs, Matrix& actions) override;
  // Exploration action: a sample of the policy with the caller's standard-normal noise.
  void sample_action(ConstMatrixRef raw_obs, ConstMatrixRef noise, Matrix& actions);
  const StateNormalizer& normalizer() const override { return normalizer_; }
  std::vector<StateRecord> training_state() override;

  const SacConfig& config() const { return config_; }
  std::int64_t total_steps() const { return total_it_; }
  float alpha() const;
  const Parameters& policy_params() const { return actor_net_.params; }
  const Parameters& critic_params() const { return critic_net_.params; }
  const Parameters& critic_target_params() const { return critic_target_; }
  const TanhGaussianPolicy& policy() const { return actor_; }
  double flops_per_step(int batch_size) const;

 private:
  SacConfig config_;
  int obs_dim_, act_dim_;
  float target_entropy_;
  StateNormalizer normalizer_;
  Rng rng_;
  std::int64_t total_it_ = 0;

  ParamLayout actor_layout_, critic_layout_, alpha_layout_;
  TanhGaussianPolicy actor_;
  TwinCritic critic_;
  TrainedNet actor_net_, critic_net_, alpha_net_;  // alpha_net_: one view "log_alpha" (1 x 1)
  Parameters critic_target_;

  TanhGaussianWorkspace ws_pi_, ws_next_, ws_act_;
  TwinCriticWorkspace ws_critic_, ws_critic_pi_, ws_critic_target_;
  SacNoise noise_;
  Matrix dq_pi1_, dq_pi2_, dpi_action_, dq1_, dq2_;
  RowVector target_q_, dlogp_pi_;
};

// ---- Policy files (the actor alone) ------------------------------------------------------

struct PolicyFileInfo {
  std::int64_t env_steps = 0;     // environment steps of training when it was saved
  double eval_return_mean = 0;    // its evaluation (deterministic actions)
  double eval_return_std = 0;
  int eval_episodes = 0;
};

// Records: "actor.values" (DeterministicActor, prefix "actor."), "actor_log_std.values"
// (views actor_log_std.weight, actor_log_std.bias: the policy's log-std head), "normalizer"
// (identity), ints "env_steps", "eval_episodes", "max_action_milli", "hidden.<i>", and block
// "eval" (views return_mean, return_std).
void save_policy_file(const std::string& path, const Sac& sac, const PolicyFileInfo& info);

// A policy file read back: the deterministic actor (as hipode-collect runs it) and the full
// tanh-Gaussian policy (for stochastic behaviour, as D4RL sampled).
struct LoadedPolicy {
  ParamLayout actor_layout, policy_layout;
  DeterministicActor actor;
  Parameters actor_params;
  TanhGaussianPolicy policy;
  Parameters policy_params;
  PolicyFileInfo info;
};
LoadedPolicy load_policy_file(const std::string& path, int obs_dim, int act_dim, const std::vector<int>& hidden,
                              float max_action = 1.0f);

// ---- The online loop -------------------------------------------------------------------------

class SacOnlineTrainer {
 public:
  SacOnlineTrainer(const SacOnlineConfig& config, OnlineEnv& env);

  // One environment step (uniform action before start_steps, a policy sample after), its
  // transition into the replay, then updates_per_step gradient steps once past update_after.
  void step();

  // Everything needed to continue bit for bit. Written to <path>.tmp and renamed.
  void save(const std::string& path) const;
  // Restores a save() of a run with the same configuration (seed, sizes: a mismatch is a
  // CheckpointError naming it), then replays the episode in progress in the environment and
  // checks every observation against the replay.
  void load(const std::string& path);

  const SacOnlineConfig& config() const { return config_; }
  Sac& learner() { return sac_; }
  const Sac& learner() const { return sac_; }
  const TransitionDataset& replay() const { return replay_; }
  std::int64_t env_steps() const { return env_steps_; }
  std::int64_t episodes_started() const { return episodes_; }
  bool in_episode() const { return in_episode_; }
  std::int64_t episode_steps() const { return episode_steps_; }
  // Returns and lengths of the finished training episodes, in order.
  const std::vector<float>& episode_returns() const { return episode_returns_; }
  const std::vector<float>& episode_lengths() const { return episode_lengths_; }
  const Metrics& last_update() const { return last_update_; }
  // Reset seed of training episode k.
  std::uint64_t episode_seed(std::int64_t episode) const;

 private:
  void store_transition(const float* obs, const float* action, float reward, const float* next_obs, bool terminal);
  std::size_t replay_index(std::int64_t back) const;  // index of the transition `back` steps ago (1 = last)

  SacOnlineConfig config_;
  OnlineEnv& env_;
  Sac sac_;
  Rng rng_;  // uniform actions, exploration noise, batch sampling
  StateNormalizer identity_;
  TransitionDataset replay_;
  std::size_t replay_next_ = 0;  // ring write position once full
  std::int64_t env_steps_ = 0;
  std::int64_t episodes_ = 0;    // episodes started
  std::int64_t episode_steps_ = 0;
  double episode_return_ = 0;
  bool in_episode_ = false;
  std::vector<float> episode_returns_, episode_lengths_;
  std::vector<float> obs_, next_obs_;
  Matrix obs_col_, noise_col_, action_col_;
  Batch batch_;
  Metrics last_update_;
};

}  // namespace hipode::nn
