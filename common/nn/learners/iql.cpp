#include "nn/learners/iql.hpp"

#include "nn/losses.hpp"
#include "nn/portable_math.hpp"

namespace hipode::nn {

Iql::Iql(const IqlConfig& config, int obs_dim, int act_dim, StateNormalizer normalizer)
    : config_(config),
      obs_dim_(obs_dim),
      act_dim_(act_dim),
      normalizer_(std::move(normalizer)),
      rng_(config.seed),
      actor_(obs_dim, act_dim, config.hidden, actor_layout_),
      q_(obs_dim, act_dim, {0, config.hidden, 0}, q_layout_),
      v_({obs_dim, config.hidden, 1}, v_layout_, "v."),
      actor_net_(actor_layout_, {config.actor_lr}),
      q_net_(q_layout_, {config.qf_lr}),
      v_net_(v_layout_, {config.vf_lr}),
      q_target_(q_layout_, false) {
  actor_.init(actor_net_.params, rng_);
  q_.init(q_net_.params, rng_);
  v_.init(v_net_.params, rng_);
  q_target_.copy_values_from(q_net_.params);
}

Metrics Iql::train_step(const Batch& b) {
  Metrics metrics;
  const Eigen::Index n = b.size();
  const float inv_n = 1.0f / static_cast<float>(n);

  // No-grad quantities: V(s') and min target Q(s, a).
  next_v_ = v_.forward(v_net_.params, ws_next_v_, b.next_obs);
  q_.forward(q_target_, ws_q_target_, b.obs, b.actions);
  twin_min(target_q_, q_.q_value(ws_q_target_, 0), q_.q_value(ws_q_target_, 1));

  // ---- V: expectile regression, L = mean |expectile - 1(u < 0)| u^2, u = Q_target - V ----
  const Matrix& v = v_.forward(v_net_.params, ws_v_, b.obs);
  adv_ = target_q_ - v;
  weight_ = (adv_.array() < 0.0f).select(1.0f - config_.expectile, RowVector::Constant(n, config_.expectile));
  const double v_loss = mean_in_double(weight_.array() * adv_.array().square());
  dv_ = (-2.0f * inv_n) * (weight_.array() * adv_.array()).matrix();
  v_net_.params.zero_grad();
  v_.backward(v_net_.params, ws_v_, dv_, nullptr);
  v_net_.adam.step(v_net_.params);

  // ---- Q: (mse(Q1, y) + mse(Q2, y)) / 2, y = r + gamma (1 - d) V(s') ----
  targets_ = b.rewards + (config_.discount * (1.0f - b.terminals.array()) * next_v_.array()).matrix();
  q_.forward(q_net_.params, ws_q_, b.obs, b.actions);
  const Matrix& q1 = q_.q_value(ws_q_, 0);
  const Matrix& q2 = q_.q_value(ws_q_, 1);
  const double q_loss = 0.5 * (mse_loss(q1, targets_) + mse_loss(q2, targets_));
  mse_loss_backward(dq1_, q1, targets_, 0.5f);
  mse_loss_backward(dq2_, q2, targets_, 0.5f);
  q_net_.params.zero_grad();
  q_.backward(q_net_.params, ws_q_, dq1_, dq2_, nullptr);
  q_net_.adam.step(q_net_.params);
  soft_update(q_target_, q_net_.params, config_.tau);

  // ---- Policy: L = mean( min(exp(beta adv), max) * -log pi(a|s) ), cosine lr ----
  const RowVector exp_adv = nn::exp(config_.beta * adv_).cwiseMin(config_.exp_adv_max);
  const RowVector& logp = actor_.log_prob(actor_net_.params, ws_actor_, b.obs, b.actions);
  const double policy_loss = -mean_in_double(exp_adv.array() * logp.array());
  dlogp_ = -inv_n * exp_adv;
  actor_net_.params.zero_grad();
  actor_.backward(actor_net_.params, ws_actor_, b.actions, dlogp_);
  const float actor_lr = cosine_annealing_lr(config_.actor_lr, total_it_, config_.max_steps);
  actor_net_.adam.step(actor_net_.params, actor_lr);
  ++total_it_;

  metrics["value_loss"] = v_loss;
  metrics["q_loss"] = q_loss;
  metrics["actor_loss"] = policy_loss;
  metrics["actor_lr"] = actor_lr;
  metrics["adv_mean"] = mean(adv_);
  return metrics;
}

void Iql::act(ConstMatrixRef raw_obs, Matrix& actions) {
  Matrix obs = raw_obs;
  normalizer_.apply(obs);
  const Matrix& mean = actor_.mean(actor_net_.params, ws_act_, obs);
  actions = (config_.max_action * mean).cwiseMax(-config_.max_action).cwiseMin(config_.max_action);
}

double Iql::flops_per_step(int batch_size) const {
  const double b = batch_size;
  const double v = 2.0 * v_.forward_macs_per_sample() * b;
  const double q = 2.0 * q_.forward_macs_per_sample() * b;
  const double pi = 2.0 * actor_.mlp().forward_macs_per_sample() * b;
  // V: next fwd + fwd + bwd(2x); Q: target fwd + fwd + bwd(2x); pi: fwd + bwd(2x).
  return 4 * v + 4 * q + 3 * pi;
}

std::vector<StateRecord> Iql::training_state() {
  return {{"total_steps", &total_it_},
          {"rng", &rng_},
          {"normalizer", &normalizer_},
          {"actor", &actor_net_},
          {"q", &q_net_},
          {"v", &v_net_},
          {"q_target", &q_target_}};
}

}  // namespace hipode::nn
