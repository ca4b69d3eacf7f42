#include "nn/learners/cql.hpp"

#include <cmath>

#include "nn/losses.hpp"
#include "nn/portable_math.hpp"

namespace hipode::nn {

Cql::Cql(const CqlConfig& config, int obs_dim, int act_dim, StateNormalizer normalizer)
    : config_(config),
      obs_dim_(obs_dim),
      act_dim_(act_dim),
      target_entropy_(config.target_entropy != 0.0f ? config.target_entropy : -static_cast<float>(act_dim)),
      normalizer_(std::move(normalizer)),
      rng_(config.seed),
      actor_(obs_dim, act_dim, config.actor_hidden, {config.max_action}, actor_layout_),
      critic_(obs_dim, act_dim, {0, config.critic_hidden, 0}, critic_layout_),
      actor_net_(actor_layout_, {config.policy_lr}),
      critic_net_(critic_layout_, {config.qf_lr}),
      critic_target_(critic_layout_, false) {
  alpha_layout_.add("log_alpha", 1, 1);
  alpha_net_ = TrainedNet(alpha_layout_, {config.policy_lr});
  actor_.init(actor_net_.params, rng_);
  critic_.init(critic_net_.params, rng_);
  critic_target_.copy_values_from(critic_net_.params);
}

Metrics Cql::train_step(const Batch& b) {
  const Eigen::Index n = b.size(), m = n * config_.cql_n_actions;
  ensure_shape(noise_.policy, act_dim_, n);
  ensure_shape(noise_.next_policy, act_dim_, n);
  ensure_shape(noise_.current, act_dim_, m);
  ensure_shape(noise_.next, act_dim_, m);
  ensure_shape(noise_.random_actions, act_dim_, m);
  rng_.fill_normal(noise_.policy);
  rng_.fill_normal(noise_.next_policy);
  rng_.fill_normal(noise_.current);
  rng_.fill_normal(noise_.next);
  rng_.fill_uniform(noise_.random_actions, -1.0f, 1.0f);
  return train_step(b, noise_);
}

Metrics Cql::train_step(const Batch& b, const CqlNoise& noise) {
  Metrics metrics;
  ++total_it_;
  const Eigen::Index n = b.size();
  const int k = config_.cql_n_actions;
  const float inv_n = 1.0f / static_cast<float>(n);

  // ---- Policy sample, temperature and policy loss: mean(alpha log pi - min Q(s, a~pi)) ----
  actor_.sample(actor_net_.params, ws_pi_, b.obs, noise.policy);
  const float log_alpha = alpha_net_.params.values()(0);
  const float alpha = config_.use_automatic_entropy_tuning ? std::exp(log_alpha) * config_.alpha_multiplier : 0.0f;
  const double mean_entropy_gap = mean_in_double(ws_pi_.log_prob.array() + target_entropy_);
  const double alpha_loss = -log_alpha * mean_entropy_gap;

  critic_.forward(critic_net_.params, ws_critic_pi_, b.obs, ws_pi_.action);
  const Matrix& qp1 = critic_.q_value(ws_critic_pi_, 0);
  const Matrix& qp2 = critic_.q_value(ws_critic_pi_, 1);
  const Eigen::ArrayXXd policy_terms =
      alpha * ws_pi_.log_prob.array().cast<double>() - qp1.cwiseMin(qp2).array().cast<double>();
  const double policy_loss = sum(policy_terms.data(), static_cast<long>(policy_terms.size())) / static_cast<double>(n);
  // d/dQ of -min(Q1, Q2): -1/B to the smaller critic only (torch.min's gradient routing).
  dq_pi1_ = (qp1.array() <= qp2.array()).select(-inv_n, Eigen::ArrayXXf::Zero(1, n)).matrix();
  dq_pi2_ = (qp1.array() <= qp2.array()).select(0.0f, Eigen::ArrayXXf::Constant(1, n, -inv_n)).matrix();
  critic_.backward(critic_net_.params, ws_critic_pi_, dq_pi1_, dq_pi2_, &dpi_action_, Mlp::Grads::kInputOnly);
  dlogp_pi_ = RowVector::Constant(n, alpha * inv_n);
  actor_net_.params.zero_grad();
  actor_.backward(actor_net_.params, ws_pi_, dpi_action_, dlogp_pi_);

  // ---- TD target from a fresh policy sample at s' (no entropy backup, CORL default) ----
  actor_.sample(actor_net_.params, ws_next_, b.next_obs, noise.next_policy);
  critic_.forward(critic_target_, ws_critic_target_, b.next_obs, ws_next_.action);
  twin_min(target_q_, critic_.q_value(ws_critic_target_, 0), critic_.q_value(ws_critic_target_, 1));
  td_target_ = b.rewards + (config_.discount * (1.0f - b.terminals.array()) * target_q_.array()).matrix();

  // ---- One critic pass over [data | random | pi(s) | pi(s')] actions, all at s ----
  repeat_columns(obs_rep_, b.obs, k);
  repeat_columns(next_obs_rep_, b.next_obs, k);
  actor_.sample(actor_net_.params, ws_cur_rep_, obs_rep_, noise.current);
  actor_.sample(actor_net_.params, ws_next_rep_, next_obs_rep_, noise.next);
  const Eigen::Index m = n * k;
  ensure_shape(big_obs_, obs_dim_, n + 3 * m);
  ensure_shape(big_act_, act_dim_, n + 3 * m);
  big_obs_.leftCols(n) = b.obs;
  big_act_.leftCols(n) = b.actions;
  for (int s = 0; s < 3; ++s) big_obs_.middleCols(n + s * m, m) = obs_rep_;
  big_act_.middleCols(n, m) = noise.random_actions;
  big_act_.middleCols(n + m, m) = ws_next_rep_.action;
  big_act_.middleCols(n + 2 * m, m) = ws_cur_rep_.action;
  critic_.forward(critic_net_.params, ws_critic_big_, big_obs_, big_act_);

  // Importance weights: log density of U(-1, 1)^d and of the policy samples.
  const float random_log_density = static_cast<float>(act_dim_ * std::log(0.5));
  double qf_loss[2] = {0, 0}, cql_diff[2] = {0, 0};
  const float temp = config_.cql_temp;
  Eigen::ArrayXf cat(3 * k);
  for (int c = 0; c < 2; ++c) {
    const Matrix& q = critic_.q_value(ws_critic_big_, c);  // (1 x n + 3m)
    ensure_shape(dq_big_[c], 1, n + 3 * m);
    qf_loss[c] = mse_loss(q.leftCols(n), td_target_);
    dq_big_[c].leftCols(n) = (2.0f * inv_n) * (q.leftCols(n) - td_target_) -
                             RowVector::Constant(n, config_.cql_alpha * inv_n);
    double diff_sum = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      for (int j = 0; j < k; ++j) {
        cat(j) = q(0, n + i * k + j) - random_log_density;
        cat(k + j) = q(0, n + m + i * k + j) - ws_next_rep_.log_prob(i * k + j);
        cat(2 * k + j) = q(0, n + 2 * m + i * k + j) - ws_cur_rep_.log_prob(i * k + j);
      }
      const float peak = cat.maxCoeff();
      Eigen::VectorXf e = ((cat - peak) / temp).matrix();
      exp_in_place(e);
      const float sum = nn::sum(e.data(), static_cast<long>(e.size()));
      const float ood = temp * (std::log(sum) + peak / temp);
      diff_sum += ood - q(0, i);
      // d/dcat of temp * logsumexp(cat / temp) is softmax(cat / temp).
      const Eigen::ArrayXf w = (config_.cql_alpha * inv_n) * e.array() / sum;
      for (int j = 0; j < k; ++j) {
        dq_big_[c](0, n + i * k + j) = w(j);
        dq_big_[c](0, n + m + i * k + j) = w(k + j);
        dq_big_[c](0, n + 2 * m + i * k + j) = w(2 * k + j);
      }
    }
    cql_diff[c] = diff_sum / static_cast<double>(n);
  }
  critic_net_.params.zero_grad();
  critic_.backward(critic_net_.params, ws_critic_big_, dq_big_[0], dq_big_[1], nullptr);

  // ---- Steps in CORL's order: temperature, actor, critics; then target critics ----
  if (config_.use_automatic_entropy_tuning) {
    alpha_net_.params.grads()(0) = static_cast<float>(-mean_entropy_gap);
    alpha_net_.adam.step(alpha_net_.params);
  }
  actor_net_.adam.step(actor_net_.params);
  critic_net_.adam.step(critic_net_.params);
  soft_update(critic_target_, critic_net_.params, config_.tau);

  metrics["policy_loss"] = policy_loss;
  metrics["alpha_loss"] = alpha_loss;
  metrics["alpha"] = alpha;
  metrics["log_pi"] = mean(ws_pi_.log_prob);
  metrics["qf1_loss"] = qf_loss[0];
  metrics["qf2_loss"] = qf_loss[1];
  metrics["cql_diff1"] = cql_diff[0];
  metrics["cql_diff2"] = cql_diff[1];
  metrics["qf_loss"] = qf_loss[0] + qf_loss[1] + config_.cql_alpha * (cql_diff[0] + cql_diff[1]);
  return metrics;
}

void Cql::act(ConstMatrixRef raw_obs, Matrix& actions) {
  Matrix obs = raw_obs;
  normalizer_.apply(obs);
  actor_.deterministic_action(actor_net_.params, ws_act_, obs, actions);
}

double Cql::flops_per_step(int batch_size) const {
  const double b = batch_size, k = config_.cql_n_actions;
  const double q = 2.0 * critic_.forward_macs_per_sample();   // both critics, per sample
  const double pi = 2.0 * actor_.mlp().forward_macs_per_sample();
  // Actor: sample at s (fwd+bwd), s' (fwd), 2k samples (fwd). Critics: at pi(s) fwd + dX,
  // target at s', and the big (1 + 3k) B pass forward + backward.
  return b * (3 * pi + pi + 2 * k * pi) + b * (2 * q + q + 3 * (1 + 3 * k) * q);
}

std::vector<StateRecord> Cql::training_state() {
  return {{"total_steps", &total_it_},
          {"rng", &rng_},
          {"normalizer", &normalizer_},
          {"actor", &actor_net_},
          {"critic", &critic_net_},
          {"log_alpha", &alpha_net_},
          {"critic_target", &critic_target_}};
}

}  // namespace hipode::nn
