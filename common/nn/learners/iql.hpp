// IQL (Kostrikov, Nair & Levine, 2021, "Offline RL with Implicit Q-Learning"), following
// CORL's iql.py: expectile regression of V toward min target Q, Q toward r + gamma V(s'),
// and advantage-weighted regression of a Gaussian policy.
#pragma once

#include <cstdint>
#include <vector>

#include "nn/learners/learner.hpp"
#include "nn/models.hpp"

namespace hipode::nn {

struct IqlConfig {
  float discount = 0.99f;          // gamma
  float tau = 0.005f;              // Polyak rate of the target Q networks
  float expectile = 0.7f;          // iql_tau: expectile of the V regression
  float beta = 3.0f;               // inverse temperature of the advantage weights
  float exp_adv_max = 100.0f;      // clip of exp(beta * advantage)
  float actor_lr = 3e-4f;          // Adam learning rates
  float qf_lr = 3e-4f;
  float vf_lr = 3e-4f;
  std::int64_t max_steps = 1000000;  // length of the actor's cosine learning-rate schedule
  float max_action = 1.0f;
  std::vector<int> hidden = {256, 256};  // actor, Q and V networks
  std::uint64_t seed = 0;
};

class Iql final : public Learner {
 public:
  Iql(const IqlConfig& config, int obs_dim, int act_dim, StateNormalizer normalizer);

  const char* name() const override { return "iql"; }
  Metrics train_step(const Batch& batch) override;
  void act(ConstMatrixRef raw_obs, Matrix& actions) override;
  const StateNormalizer& normalizer() const override { return normalizer_; }
  std::vector<StateRecord> training_state() override;
  double flops_per_step(int batch_size) const;

 private:
  IqlConfig config_;
  int obs_dim_, act_dim_;
  StateNormalizer normalizer_;
  Rng rng_;
  std::int64_t total_it_ = 0;

  ParamLayout actor_layout_, q_layout_, v_layout_;
  GaussianPolicy actor_;
  TwinCritic q_;
  Mlp v_;
  TrainedNet actor_net_, q_net_, v_net_;
  Parameters q_target_;

  GaussianPolicyWorkspace ws_actor_, ws_act_;
  TwinCriticWorkspace ws_q_, ws_q_target_;
  MlpWorkspace ws_v_, ws_next_v_;
  RowVector target_q_, next_v_, adv_, weight_, dlogp_, targets_;
  Matrix dv_, dq1_, dq2_;
};

}  // namespace hipode::nn
