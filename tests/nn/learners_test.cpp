// End-to-end learner tests on the point-mass LQR problem (point_mass_lqr.hpp): each
// learner trains offline on data from a timid, noisy behaviour policy and must approach
// the exact optimal (LQR) policy. Plus checkpoint round trips of whole learners.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "nn/learners/cql.hpp"
#include "nn/learners/iql.hpp"
#include "nn/learners/td3_bc.hpp"
#include "point_mass_lqr.hpp"

namespace hipode::nn {
namespace {

using testing::PointMassLqr;

constexpr double kBehaviourGain = 0.4;   // behaviour uses 0.4 K: far from optimal
constexpr double kBehaviourNoise = 0.5;  // action noise std (covers the optimal actions)

struct LqrOutcome {
  double optimal, behaviour, learned;
  double behaviour_mean;  // return of the behaviour's noise-free controller -0.4 K s
  double action_error;  // mean |a - a*| over evaluation states
  // Fraction of the behaviour -> optimal return gap the learner closed (1 = optimal).
  double gap_closed() const { return (learned - behaviour) / (optimal - behaviour); }
};

// Tolerances (fixed seeds make the runs deterministic; margins absorb code changes):
// close >= 85% of the return gap between the noisy behaviour and the LQR optimum, beat
// the behaviour's noise-free controller, and act within 0.3 (of max 2) of a* on average.
constexpr double kMinGapClosed = 0.85;
constexpr double kMaxActionError = 0.3;

void expect_near_optimal(const LqrOutcome& out) {
  EXPECT_GT(out.gap_closed(), kMinGapClosed);
  EXPECT_GT(out.learned, out.behaviour_mean);
  EXPECT_LT(out.action_error, kMaxActionError);
}

LqrOutcome train_and_evaluate(Learner& learner, const PointMassLqr& lqr, const TransitionDataset& data, int steps,
                              int batch_size, std::uint64_t seed) {
  Rng rng(seed);
  Batch batch;
  for (int i = 0; i < steps; ++i) {
    sample_batch(data, learner.normalizer(), batch_size, rng, batch);
    learner.train_step(batch);
  }
  Matrix obs(2, 1), action;
  auto policy = [&](const Eigen::Vector2d& s) {
    obs << static_cast<float>(s(0)), static_cast<float>(s(1));
    learner.act(obs, action);
    return static_cast<double>(action(0, 0));
  };
  LqrOutcome out;
  out.optimal = lqr.evaluate([&](const Eigen::Vector2d& s) { return lqr.optimal_action(s); });
  Rng behaviour_rng(99);
  out.behaviour = lqr.evaluate([&](const Eigen::Vector2d& s) {
    return std::clamp(-kBehaviourGain * lqr.K.dot(s) + kBehaviourNoise * behaviour_rng.normal(), -2.0, 2.0);
  });
  out.behaviour_mean = lqr.evaluate([&](const Eigen::Vector2d& s) { return -kBehaviourGain * lqr.K.dot(s); });
  out.learned = lqr.evaluate(policy);
  Rng state_rng(7);
  double err = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d s = lqr.initial_state(state_rng);
    err += std::abs(policy(s) - lqr.optimal_action(s));
  }
  out.action_error = err / 200;
  std::printf("[ %-6s ] return: optimal %.4f behaviour %.4f (noise-free %.4f) learned %.4f; gap closed %.3f; "
              "mean |a - a*| %.4f\n",
              learner.name(), out.optimal, out.behaviour, out.behaviour_mean, out.learned, out.gap_closed(),
              out.action_error);
  return out;
}

class LearnersOnLqr : public ::testing::Test {
 protected:
  PointMassLqr lqr;
  TransitionDataset data;
  void SetUp() override {
    Rng rng(2024);
    data = lqr.make_dataset(rng, 100, 50, kBehaviourGain, kBehaviourNoise);
  }
};

TEST_F(LearnersOnLqr, RiccatiSolutionIsAFixedPointAndBeatsPerturbedGains) {
  const double s = lqr.R + lqr.gamma * lqr.B.dot(lqr.P * lqr.B);
  const Eigen::RowVector2d bpa = lqr.B.transpose() * lqr.P * lqr.A;
  const Eigen::Matrix2d rhs =
      lqr.Q + lqr.gamma * lqr.A.transpose() * lqr.P * lqr.A - lqr.gamma * lqr.gamma * bpa.transpose() * bpa / s;
  EXPECT_LT((rhs - lqr.P).cwiseAbs().maxCoeff(), 1e-9);
  const double best = lqr.evaluate([&](const Eigen::Vector2d& x) { return lqr.optimal_action(x); });
  for (double scale : {0.8, 1.2})
    EXPECT_LT(lqr.evaluate([&](const Eigen::Vector2d& x) { return -scale * lqr.K.dot(x); }), best);
}

TEST_F(LearnersOnLqr, Td3BcApproachesOptimalPolicy) {
  Td3BcConfig config;
  config.max_action = lqr.max_action;
  config.discount = static_cast<float>(lqr.gamma);
  config.actor_hidden = config.critic_hidden = {64, 64};
  config.seed = 1;
  Td3Bc learner(config, 2, 1, StateNormalizer::fit(data));
  const LqrOutcome out = train_and_evaluate(learner, lqr, data, 6000, 256, 11);
  expect_near_optimal(out);
}

TEST_F(LearnersOnLqr, IqlApproachesOptimalPolicy) {
  IqlConfig config;
  config.max_action = lqr.max_action;
  config.discount = static_cast<float>(lqr.gamma);
  config.hidden = {64, 64};
  config.max_steps = 6000;
  config.seed = 2;
  Iql learner(config, 2, 1, StateNormalizer::fit(data));
  const LqrOutcome out = train_and_evaluate(learner, lqr, data, 6000, 256, 12);
  expect_near_optimal(out);
}

TEST_F(LearnersOnLqr, CqlApproachesOptimalPolicy) {
  CqlConfig config;
  config.max_action = lqr.max_action;
  config.discount = static_cast<float>(lqr.gamma);
  config.actor_hidden = config.critic_hidden = {64, 64};
  config.seed = 3;
  Cql learner(config, 2, 1, StateNormalizer::fit(data));
  const LqrOutcome out = train_and_evaluate(learner, lqr, data, 3000, 256, 13);
  expect_near_optimal(out);
}

}  // namespace
}  // namespace hipode::nn
