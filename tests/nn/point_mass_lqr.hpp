// A continuous-control problem with an exactly computable optimal policy, for testing
// learners end to end: a 1-D point mass (state: position, velocity; action: force),
//   s' = A s + B a,  r(s, a) = -(s^T Q s + a^T R a),  discount gamma,
// whose optimal policy is linear, a* = -K s, from the discounted Riccati equation
//   P = Q + g A^T P A - g^2 A^T P B (R + g B^T P B)^-1 B^T P A,  K = g (R + g B^T P B)^-1 B^T P A.
#pragma once

#include <Eigen/Dense>
#include <functional>

#include "nn/learners/replay.hpp"
#include "nn/rng.hpp"

namespace hipode::nn::testing {

struct PointMassLqr {
  double dt = 0.1;
  double gamma = 0.9;
  float max_action = 2.0f;
  Eigen::Matrix2d A{{1.0, 0.1}, {0.0, 1.0}};
  Eigen::Vector2d B{0.005, 0.1};
  Eigen::Matrix2d Q{{1.0, 0.0}, {0.0, 0.1}};
  double R = 0.1;
  Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
  Eigen::RowVector2d K = Eigen::RowVector2d::Zero();

  PointMassLqr() { solve(); }

  void solve() {
    P = Q;
    for (int i = 0; i < 10000; ++i) {
      const double s = R + gamma * B.dot(P * B);
      const Eigen::RowVector2d bpa = B.transpose() * P * A;
      const Eigen::Matrix2d next = Q + gamma * A.transpose() * P * A - gamma * gamma * bpa.transpose() * bpa / s;
      const bool converged = (next - P).cwiseAbs().maxCoeff() < 1e-13;
      P = next;
      if (converged) break;
    }
    K = gamma * (B.transpose() * P * A) / (R + gamma * B.dot(P * B));
  }

  double optimal_action(const Eigen::Vector2d& s) const { return -K.dot(s); }
  double reward(const Eigen::Vector2d& s, double a) const { return -(s.dot(Q * s) + R * a * a); }
  Eigen::Vector2d step(const Eigen::Vector2d& s, double a) const { return A * s + B * a; }

  Eigen::Vector2d initial_state(Rng& rng) const {
    return {rng.uniform(-0.4f, 0.4f), rng.uniform(-0.2f, 0.2f)};
  }

  // Behaviour: a = clip(-gain_scale K s + noise_std N(0, 1)), i.e. a timid, noisy controller.
  // Rewards are stored times reward_scale (a positive scale leaves the optimal policy as is;
  // conservative learners need returns of D4RL-like magnitude relative to their penalties).
  TransitionDataset make_dataset(Rng& rng, int episodes, int horizon, double gain_scale, double noise_std,
                                 double reward_scale = 1.0) const {
    TransitionDataset data;
    data.obs_dim = 2;
    data.act_dim = 1;
    data.reserve(static_cast<std::size_t>(episodes) * horizon);
    for (int e = 0; e < episodes; ++e) {
      Eigen::Vector2d s = initial_state(rng);
      for (int t = 0; t < horizon; ++t) {
        double a = -gain_scale * K.dot(s) + noise_std * rng.normal();
        a = std::clamp(a, -static_cast<double>(max_action), static_cast<double>(max_action));
        const Eigen::Vector2d next = step(s, a);
        const float o[2] = {static_cast<float>(s(0)), static_cast<float>(s(1))};
        const float no[2] = {static_cast<float>(next(0)), static_cast<float>(next(1))};
        const float af = static_cast<float>(a);
        // Episodes end by time limit, never by termination: always bootstrap.
        data.add(o, &af, static_cast<float>(reward_scale * reward(s, a)), no, false);
        s = next;
      }
    }
    return data;
  }

  // Mean discounted return over `starts` from fixed initial states (seeded), horizon steps.
  double evaluate(const std::function<double(const Eigen::Vector2d&)>& policy, int starts = 64,
                  int horizon = 80, std::uint64_t seed = 12345) const {
    Rng rng(seed);
    double total = 0;
    for (int e = 0; e < starts; ++e) {
      Eigen::Vector2d s = initial_state(rng);
      double discount = 1.0;
      for (int t = 0; t < horizon; ++t) {
        const double a = policy(s);
        total += discount * reward(s, a);
        s = step(s, a);
        discount *= gamma;
      }
    }
    return total / starts;
  }
};

}  // namespace hipode::nn::testing
