#include "nn/adam.hpp"

#include <cmath>
#include <stdexcept>

namespace hipode::nn {

Adam::Adam(const AdamConfig& config, const ParamLayout& layout) : config_(config) {
  const auto n = static_cast<Eigen::Index>(layout.size());
  state_.m = Vector::Zero(n);
  state_.v = Vector::Zero(n);
}

void Adam::step(Parameters& params, float lr) {
  const Eigen::Index n = params.values().size();
  if (state_.m.size() != n || params.grads().size() != n)
    throw std::invalid_argument("Adam::step: optimizer and parameter sizes differ");
  ++state_.step;
  // Bias corrections in double, as PyTorch computes them with Python floats.
  const double t = static_cast<double>(state_.step);
  const double bias_correction1 = 1.0 - std::pow(static_cast<double>(config_.beta1), t);
  const double bias_correction2 = 1.0 - std::pow(static_cast<double>(config_.beta2), t);
  const float step_size = static_cast<float>(lr / bias_correction1);
  const float bias_correction2_sqrt = static_cast<float>(std::sqrt(bias_correction2));
  const float b1 = config_.beta1, b2 = config_.beta2, eps = config_.eps, wd = config_.weight_decay;
  float* p = params.values().data();
  const float* g_in = params.grads().data();
  float* m = state_.m.data();
  float* v = state_.v.data();
  for (Eigen::Index i = 0; i < n; ++i) {
    const float g = wd != 0.0f ? g_in[i] + wd * p[i] : g_in[i];
    m[i] = b1 * m[i] + (1.0f - b1) * g;
    v[i] = b2 * v[i] + (1.0f - b2) * g * g;
    const float denom = std::sqrt(v[i]) / bias_correction2_sqrt + eps;
    p[i] -= step_size * (m[i] / denom);
  }
}

float cosine_annealing_lr(float base_lr, std::int64_t step, std::int64_t total_steps, float min_lr) {
  if (total_steps <= 0) return base_lr;
  const double progress = static_cast<double>(step) / static_cast<double>(total_steps);
  return static_cast<float>(min_lr + (base_lr - min_lr) * (1.0 + std::cos(M_PI * progress)) / 2.0);
}

}  // namespace hipode::nn
