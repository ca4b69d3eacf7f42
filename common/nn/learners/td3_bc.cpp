#include "nn/learners/td3_bc.hpp"

#include "nn/losses.hpp"
#include "nn/portable_math.hpp"

namespace hipode::nn {

Td3Bc::Td3Bc(const Td3BcConfig& config, int obs_dim, int act_dim, StateNormalizer normalizer)
    : config_(config),
      obs_dim_(obs_dim),
      act_dim_(act_dim),
      normalizer_(std::move(normalizer)),
      rng_(config.seed),
      actor_(obs_dim, act_dim, config.actor_hidden, config.max_action, actor_layout_),
      critic_(obs_dim, act_dim, {0, config.critic_hidden, 0}, critic_layout_),
      actor_net_(actor_layout_, {config.actor_lr}),
      critic_net_(critic_layout_, {config.critic_lr}),
      actor_target_(actor_layout_, false),
      critic_target_(critic_layout_, false) {
  actor_.init(actor_net_.params, rng_);
  critic_.init(critic_net_.params, rng_);
  actor_target_.copy_values_from(actor_net_.params);
  critic_target_.copy_values_from(critic_net_.params);
}

Metrics Td3Bc::train_step(const Batch& b) {
  Metrics metrics;
  ++total_it_;
  const Eigen::Index n = b.size();
  const float max_action = config_.max_action;

  // ---- Critic target: r + gamma (1 - d) min Q'(s', clip(pi'(s') + clip(noise))) ----
  ensure_shape(noise_, act_dim_, n);
  rng_.fill_normal(noise_);
  const float noise_clip = config_.noise_clip * max_action;
  noise_ = (noise_ * (config_.policy_noise * max_action)).cwiseMax(-noise_clip).cwiseMin(noise_clip);
  const Matrix& next_pi = actor_.forward(actor_target_, ws_actor_target_, b.next_obs);
  next_action_ = (next_pi + noise_).cwiseMax(-max_action).cwiseMin(max_action);
  critic_.forward(critic_target_, ws_critic_target_, b.next_obs, next_action_);
  twin_min(target_q_, critic_.q_value(ws_critic_target_, 0), critic_.q_value(ws_critic_target_, 1));
  target_q_ = b.rewards + (config_.discount * (1.0f - b.terminals.array()) * target_q_.array()).matrix();

  // ---- Critic update: mse(Q1, y) + mse(Q2, y) ----
  critic_.forward(critic_net_.params, ws_critic_, b.obs, b.actions);
  const Matrix& q1 = critic_.q_value(ws_critic_, 0);
  const Matrix& q2 = critic_.q_value(ws_critic_, 1);
  const double critic_loss = mse_loss(q1, target_q_) + mse_loss(q2, target_q_);
  mse_loss_backward(dq1_, q1, target_q_);
  mse_loss_backward(dq2_, q2, target_q_);
  critic_net_.params.zero_grad();
  critic_.backward(critic_net_.params, ws_critic_, dq1_, dq2_, nullptr);
  critic_net_.adam.step(critic_net_.params);
  metrics["critic_loss"] = critic_loss;
  metrics["q1_mean"] = mean(q1);

  // ---- Delayed actor update and target updates ----
  if (total_it_ % config_.policy_freq == 0) {
    const Matrix& pi = actor_.forward(actor_net_.params, ws_actor_, b.obs);
    critic_.forward(critic_net_.params, ws_critic_pi_, b.obs, pi, 0);
    const Matrix& q = critic_.q_value(ws_critic_pi_, 0);
    const double lambda = config_.alpha / mean_in_double(q.cwiseAbs());  // detached
    const double actor_loss = -lambda * mean_in_double(q) + mse_loss(pi, b.actions);
    // dL/dQ = -lambda / B; the critic only passes dQ/da back (its grads are not wanted).
    ensure_shape(dq1_, 1, n);
    dq1_.setConstant(static_cast<float>(-lambda / static_cast<double>(n)));
    critic_.backward(critic_net_.params, ws_critic_pi_, dq1_, empty_, &dpi_, Mlp::Grads::kInputOnly);
    dpi_ += (2.0f / static_cast<float>(pi.size())) * (pi - b.actions);
    actor_net_.params.zero_grad();
    actor_.backward(actor_net_.params, ws_actor_, dpi_);
    actor_net_.adam.step(actor_net_.params);
    soft_update(critic_target_, critic_net_.params, config_.tau);
    soft_update(actor_target_, actor_net_.params, config_.tau);
    metrics["actor_loss"] = actor_loss;
    metrics["lambda"] = lambda;
  }
  return metrics;
}

void Td3Bc::act(ConstMatrixRef raw_obs, Matrix& actions) {
  Matrix obs = raw_obs;
  normalizer_.apply(obs);
  actions = actor_.forward(actor_net_.params, ws_act_, obs);
}

void Td3Bc::q_values(ConstMatrixRef raw_obs, ConstMatrixRef actions, Matrix& q) {
  Matrix obs = raw_obs;
  normalizer_.apply(obs);
  critic_.forward(critic_net_.params, ws_probe_, obs, actions);
  ensure_shape(q, 2, obs.cols());
  q.row(0) = critic_.q_value(ws_probe_, 0);
  q.row(1) = critic_.q_value(ws_probe_, 1);
}

double Td3Bc::flops_per_step(int batch_size) const {
  // FLOPs = 2 x multiply-adds; a backward pass costs two forwards (dW and dX products).
  const double b = batch_size;
  const double critic_fwd = 2.0 * critic_.forward_macs_per_sample() * b;  // both critics, FLOPs
  const double actor_fwd = 2.0 * actor_.mlp().forward_macs_per_sample() * b;
  const double q1_fwd = critic_fwd / 2;
  // Every step: target actor + target critics + critics forward, critics backward (dW + dX).
  double per_step = actor_fwd + critic_fwd + critic_fwd + 2 * critic_fwd;
  // Every policy_freq steps: actor fwd, Q1 fwd, Q1 backward dX only, actor backward (dW + dX).
  double actor_cycle = actor_fwd + q1_fwd + q1_fwd + 2 * actor_fwd;
  return per_step + actor_cycle / config_.policy_freq;
}

std::vector<StateRecord> Td3Bc::training_state() {
  return {{"total_steps", &total_it_},
          {"rng", &rng_},
          {"normalizer", &normalizer_},
          {"actor", &actor_net_},
          {"critic", &critic_net_},
          {"actor_target", &actor_target_},
          {"critic_target", &critic_target_}};
}

}  // namespace hipode::nn
