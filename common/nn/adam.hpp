// Adam over one flat parameter buffer, with torch.optim.Adam's exact update
// (PyTorch 1.13 _single_tensor_adam, amsgrad=False, maximize=False):
//   g  = grad + weight_decay * p
//   m  = beta1 m + (1 - beta1) g
//   v  = beta2 v + (1 - beta2) g^2
//   p -= (lr / (1 - beta1^t)) * m / (sqrt(v) / sqrt(1 - beta2^t) + eps)
// i.e. eps is added AFTER the square root of the bias-corrected v.
#pragma once

#include <cstdint>

#include "nn/params.hpp"

namespace hipode::nn {

struct AdamConfig {
  float lr = 3e-4f;
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
  float weight_decay = 0.0f;  // L2 added to the gradient (torch Adam, not AdamW)
};

struct AdamState {
  Vector m;                 // (n) first moment
  Vector v;                 // (n) second moment
  std::int64_t step = 0;    // number of updates applied
};

class Adam {
 public:
  Adam() = default;
  Adam(const AdamConfig& config, const ParamLayout& layout);

  const AdamConfig& config() const { return config_; }
  AdamState& state() { return state_; }
  const AdamState& state() const { return state_; }

  // One update using params.grads(); lr overrides config().lr (for schedules).
  void step(Parameters& params, float lr);
  void step(Parameters& params) { step(params, config_.lr); }

 private:
  AdamConfig config_;
  AdamState state_;
  Vector denominator_;  // scratch of step(): sqrt(v), then the whole denominator
};

// torch.optim.lr_scheduler.CosineAnnealingLR in closed form:
// lr_t = min_lr + (base_lr - min_lr) (1 + cos(pi t / total_steps)) / 2
float cosine_annealing_lr(float base_lr, std::int64_t step, std::int64_t total_steps, float min_lr = 0.0f);

}  // namespace hipode::nn
