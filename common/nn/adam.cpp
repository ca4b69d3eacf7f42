#include "nn/adam.hpp"

#include "nn/portable_math.hpp"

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
  auto p = params.values().array();
  auto m = state_.m.array();
  auto v = state_.v.array();
  // Whole-buffer passes, vectorised (a scalar loop was 12% of a TD3+BC step); sqrt and division are
  // correctly rounded (nn/portable_math.hpp's sqrt: Eigen's own is an estimate under its fast math,
  // and scalar without it), so results match the scalar formula on every build.
  if (wd != 0.0f) {
    const Eigen::ArrayXf g = params.grads().array() + wd * p;
    m = b1 * m + (1.0f - b1) * g;
    v = b2 * v + (1.0f - b2) * g.square();
  } else {
    const auto g = params.grads().array();
    m = b1 * m + (1.0f - b1) * g;
    v = b2 * v + (1.0f - b2) * g.square();
  }
  denominator_ = state_.v;
  sqrt_in_place(denominator_);
  p -= step_size * (m / (denominator_.array() / bias_correction2_sqrt + eps));
}

float cosine_annealing_lr(float base_lr, std::int64_t step, std::int64_t total_steps, float min_lr) {
  if (total_steps <= 0) return base_lr;
  const double progress = static_cast<double>(step) / static_cast<double>(total_steps);
  return static_cast<float>(min_lr + (base_lr - min_lr) * (1.0 + std::cos(M_PI * progress)) / 2.0);
}

}  // namespace hipode::nn
