#include "nn/adam.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace hipode::nn {
namespace {

// Three steps of torch.optim.Adam written out by hand in double, for two scalars.
TEST(Adam, MatchesPytorchFormulaStepByStep) {
  ParamLayout layout;
  layout.add("p", 2, 1);
  Parameters params(layout);
  params.values()(0) = 1.0f;
  params.values()(1) = -0.5f;
  AdamConfig config;
  config.lr = 0.1f;
  config.weight_decay = 0.01f;
  Adam adam(config, layout);
  double p[2] = {1.0, -0.5}, m[2] = {0, 0}, v[2] = {0, 0};
  const double grads[3][2] = {{0.3, -2.0}, {-0.1, 1e-4}, {0.7, 0.0}};
  for (int t = 1; t <= 3; ++t) {
    params.grads()(0) = static_cast<float>(grads[t - 1][0]);
    params.grads()(1) = static_cast<float>(grads[t - 1][1]);
    adam.step(params);
    for (int i = 0; i < 2; ++i) {
      const double g = grads[t - 1][i] + 0.01 * p[i];
      m[i] = 0.9 * m[i] + 0.1 * g;
      v[i] = 0.999 * v[i] + 0.001 * g * g;
      const double bc1 = 1 - std::pow(0.9, t), bc2 = 1 - std::pow(0.999, t);
      p[i] -= (0.1 / bc1) * m[i] / (std::sqrt(v[i]) / std::sqrt(bc2) + 1e-8);
      EXPECT_NEAR(params.values()(i), p[i], 1e-6 * std::max(1.0, std::abs(p[i]))) << "step " << t << " i " << i;
    }
  }
  EXPECT_EQ(adam.state().step, 3);
  // First step moves each parameter by ~lr regardless of gradient scale (Adam's hallmark).
}

TEST(Adam, EpsIsAddedAfterSquareRootOfBiasCorrectedV) {
  // With a tiny gradient the update differs measurably between eps placements.
  ParamLayout layout;
  layout.add("p", 1, 1);
  Parameters params(layout);
  AdamConfig config;
  config.lr = 1.0f;
  config.eps = 1e-3f;
  Adam adam(config, layout);
  params.grads()(0) = 1e-3f;
  adam.step(params);
  // m_hat = 1e-3, sqrt(v_hat) = 1e-3 -> update = 1e-3 / (1e-3 + 1e-3) = 0.5
  EXPECT_NEAR(params.values()(0), -0.5f, 1e-5f);
}

TEST(Adam, CosineScheduleMatchesTorchEndpoints) {
  EXPECT_FLOAT_EQ(cosine_annealing_lr(3e-4f, 0, 100), 3e-4f);
  EXPECT_NEAR(cosine_annealing_lr(3e-4f, 50, 100), 1.5e-4f, 1e-9f);
  EXPECT_NEAR(cosine_annealing_lr(3e-4f, 100, 100), 0.0f, 1e-12f);
}

}  // namespace
}  // namespace hipode::nn
