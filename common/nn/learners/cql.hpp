// CQL (Kumar et al., 2020, "Conservative Q-Learning for Offline RL"), following CORL's
// cql.py with its locomotion defaults: SAC with automatic entropy tuning plus the CQL(H)
// regulariser with importance sampling and no Lagrange multiplier:
//   Q loss += cql_alpha * mean( temp * logsumexp([Q(s,a_rand) - log U, Q(s,a_next) - log pi,
//                                                 Q(s,a_cur) - log pi] / temp) - Q(s,a) ).
#pragma once

#include <cstdint>
#include <vector>

#include "nn/learners/learner.hpp"
#include "nn/models.hpp"

namespace hipode::nn {

struct CqlConfig {
  float discount = 0.99f;            // gamma
  float tau = 5e-3f;                 // soft_target_update_rate
  float policy_lr = 3e-5f;           // actor (and entropy temperature) Adam learning rate
  float qf_lr = 3e-4f;               // critic Adam learning rate
  float cql_alpha = 10.0f;           // weight of the conservative penalty
  int cql_n_actions = 10;            // sampled actions per state, per source
  float cql_temp = 1.0f;             // logsumexp temperature
  bool use_automatic_entropy_tuning = true;
  float alpha_multiplier = 1.0f;     // SAC temperature = exp(log_alpha) * alpha_multiplier
  float target_entropy = 0.0f;       // 0 = use -act_dim
  float max_action = 1.0f;
  std::vector<int> actor_hidden = {256, 256, 256};
  std::vector<int> critic_hidden = {256, 256, 256};
  std::uint64_t seed = 0;
};

// Every random draw of one step (standard normal unless noted). train_step(batch) draws them
// from the learner's Rng; passing them in replays a step exactly (tests against PyTorch).
struct CqlNoise {
  Matrix policy;          // (act x B) sample at s for the policy and temperature losses
  Matrix next_policy;     // (act x B) sample at s' for the TD target
  Matrix current;         // (act x k B) samples at s for the CQL term, sample i at columns [i k, (i+1) k)
  Matrix next;            // (act x k B) samples at s' for the CQL term
  Matrix random_actions;  // (act x k B) U(-1, 1) actions for the CQL term
};

class Cql final : public Learner {
 public:
  Cql(const CqlConfig& config, int obs_dim, int act_dim, StateNormalizer normalizer);

  const char* name() const override { return "cql"; }
  Metrics train_step(const Batch& batch) override;
  Metrics train_step(const Batch& batch, const CqlNoise& noise);
  void act(ConstMatrixRef raw_obs, Matrix& actions) override;
  const StateNormalizer& normalizer() const override { return normalizer_; }
  std::vector<StateRecord> training_state() override;
  double flops_per_step(int batch_size) const;

 private:
  CqlConfig config_;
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

  TanhGaussianWorkspace ws_pi_, ws_next_, ws_cur_rep_, ws_next_rep_, ws_act_;
  TwinCriticWorkspace ws_critic_pi_, ws_critic_target_, ws_critic_big_;
  CqlNoise noise_;
  Matrix obs_rep_, next_obs_rep_, big_obs_, big_act_, dq_pi1_, dq_pi2_, dpi_action_, dq_big_[2], empty_;
  RowVector target_q_, td_target_, dlogp_pi_;
};

}  // namespace hipode::nn
