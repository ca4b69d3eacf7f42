// TD3+BC (Fujimoto & Gu, 2021, "A Minimalist Approach to Offline RL"), following CORL's
// td3_bc.py: TD3 with a behaviour-cloning term in the actor loss,
//   actor loss = -lambda * mean Q1(s, pi(s)) + mean (pi(s) - a)^2,  lambda = alpha / mean|Q1|.
#pragma once

#include <cstdint>
#include <vector>

#include "nn/learners/learner.hpp"
#include "nn/models.hpp"

namespace hipode::nn {

struct Td3BcConfig {
  float alpha = 2.5f;              // BC trade-off: lambda = alpha / mean |Q(s, pi(s))|
  float discount = 0.99f;          // gamma
  float tau = 0.005f;              // Polyak rate of the target networks
  float policy_noise = 0.2f;       // target policy smoothing noise std (times max_action)
  float noise_clip = 0.5f;         // smoothing noise clip (times max_action)
  int policy_freq = 2;             // actor and target updates every policy_freq critic updates
  float actor_lr = 3e-4f;          // Adam learning rates
  float critic_lr = 3e-4f;
  float max_action = 1.0f;         // actions lie in [-max_action, max_action]
  std::vector<int> actor_hidden = {256, 256};
  std::vector<int> critic_hidden = {256, 256};
  std::uint64_t seed = 0;          // network init and smoothing noise
};

class Td3Bc final : public Learner {
 public:
  Td3Bc(const Td3BcConfig& config, int obs_dim, int act_dim, StateNormalizer normalizer);

  const char* name() const override { return "td3_bc"; }
  Metrics train_step(const Batch& batch) override;
  void act(ConstMatrixRef raw_obs, Matrix& actions) override;
  const StateNormalizer& normalizer() const override { return normalizer_; }
  std::vector<StateRecord> training_state() override;

  // The critics' values of raw (unnormalized) observations (obs_dim x B) and actions (act_dim x B):
  // q (2 x B), Q1 and Q2 as the critic update sees them. For looking into a trained critic
  // (hipode-critic-probe); training never calls it.
  void q_values(ConstMatrixRef raw_obs, ConstMatrixRef actions, Matrix& q);

  const Td3BcConfig& config() const { return config_; }
  std::int64_t total_steps() const { return total_it_; }
  // Matrix-product FLOPs of one step averaged over the policy_freq cycle (for benchmarks).
  double flops_per_step(int batch_size) const;

 private:
  Td3BcConfig config_;
  int obs_dim_, act_dim_;
  StateNormalizer normalizer_;
  Rng rng_;
  std::int64_t total_it_ = 0;

  ParamLayout actor_layout_, critic_layout_;
  DeterministicActor actor_;
  TwinCritic critic_;
  TrainedNet actor_net_, critic_net_;
  Parameters actor_target_, critic_target_;

  // Per-call-site workspaces (persist across steps; no allocation after the first).
  ActorWorkspace ws_actor_, ws_actor_target_, ws_act_;
  TwinCriticWorkspace ws_critic_, ws_critic_target_, ws_critic_pi_, ws_probe_;
  Matrix noise_, next_action_, dq1_, dq2_, dpi_, empty_;
  RowVector target_q_;
};

}  // namespace hipode::nn
