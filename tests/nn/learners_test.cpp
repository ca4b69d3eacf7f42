// End-to-end learner tests on the point-mass LQR problem (point_mass_lqr.hpp): each
// learner trains offline on data from a timid, noisy behaviour policy and must approach
// the exact optimal (LQR) policy. Plus checkpoint round trips of whole learners.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "nn/learners/cql.hpp"
#include "nn/learners/iql.hpp"
#include "nn/learners/td3_bc.hpp"
#include "nn/portable_math.hpp"
#include "point_mass_lqr.hpp"

namespace hipode::nn {
namespace {

using testing::PointMassLqr;

constexpr double kBehaviourGain = 0.25;  // behaviour uses 0.25 K: far from optimal
constexpr double kBehaviourNoise = 0.5;  // action noise std (covers the optimal actions)
// Reward scale per learner, as each reference tunes it: CQL's alpha = 10 penalty assumes
// per-step rewards of order 1 (D4RL locomotion); IQL's beta = 3 assumes advantages of order
// 0.1-1 (CORL rescales its rewards for the same reason). The optimal policy is unchanged.
constexpr double kRewardScaleCql = 10.0;
constexpr double kRewardScaleDefault = 1.0;

struct LqrOutcome {
  double optimal, behaviour, learned;
  double behaviour_mean;  // return of the behaviour's noise-free controller -0.25 K s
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
  TransitionDataset data;         // rewards x kRewardScaleDefault
  TransitionDataset data_scaled;  // the same transitions, rewards x kRewardScaleCql
  void SetUp() override {
    Rng rng(2024);
    data = lqr.make_dataset(rng, 100, 50, kBehaviourGain, kBehaviourNoise, kRewardScaleDefault);
    Rng same(2024);
    data_scaled = lqr.make_dataset(same, 100, 50, kBehaviourGain, kBehaviourNoise, kRewardScaleCql);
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

  // q_values is the critic the update sees: on a batch's raw rows, its Q1 mean is the one the
  // next train_step reports (before it updates).
  Rng rng(5);
  Batch raw, normalized;
  sample_batch(data, StateNormalizer::identity(2), 256, rng, raw);
  normalized = raw;
  learner.normalizer().apply(normalized.obs);
  learner.normalizer().apply(normalized.next_obs);
  Matrix q;
  learner.q_values(raw.obs, raw.actions, q);
  ASSERT_EQ(q.rows(), 2);
  ASSERT_EQ(q.cols(), 256);
  const Matrix q1 = q.row(0);
  Metrics metrics = learner.train_step(normalized);
  EXPECT_DOUBLE_EQ(double(mean(q1)), metrics["q1_mean"]);
  // And it is the critic in the task's units at raw states. With a near-optimal policy, Q1(s, pi(s))
  // follows the optimal value -s^T P s (Riccati) with slope 1, less what TD3's target smoothing
  // noise costs: each bootstrapped step adds R E[clip(noise)^2] (noise 0.2 x max_action, clipped
  // at 0.5 x max_action), gamma / (1 - gamma) of them; the states it jostles cost a little more.
  Rng state_rng(8);
  Matrix obs(2, 200), pi;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d s = lqr.initial_state(state_rng);
    obs(0, i) = static_cast<float>(s(0));
    obs(1, i) = static_cast<float>(s(1));
  }
  learner.act(obs, pi);
  learner.q_values(obs, pi, q);
  Eigen::VectorXd critic(200), optimal(200);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d s(obs(0, i), obs(1, i));
    critic(i) = q(0, i);
    optimal(i) = -s.dot(lqr.P * s);
  }
  const Eigen::VectorXd dc = critic.array() - critic.mean(), dv = optimal.array() - optimal.mean();
  const double slope = dc.dot(dv) / dv.dot(dv), correlation = dc.dot(dv) / std::sqrt(dc.dot(dc) * dv.dot(dv));
  const double offset = critic.mean() - optimal.mean();
  const double sigma = 0.2 * lqr.max_action;  // clipped at 2.5 sigma: E[noise^2] is 0.98 sigma^2
  const double noise_cost = lqr.gamma / (1 - lqr.gamma) * lqr.R * 0.98 * sigma * sigma;
  std::printf("[ td3_bc ] Q1(s, pi(s)) against -s'Ps: correlation %.4f, slope %.3f, offset %.4f (smoothing noise "
              "costs %.4f)\n",
              correlation, slope, offset, noise_cost);
  EXPECT_GT(correlation, 0.99);
  EXPECT_NEAR(slope, 1.0, 0.1);
  EXPECT_LT(offset, -0.9 * noise_cost);
  EXPECT_GT(offset, -1.5 * noise_cost);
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
  config.cql_n_actions = 5;  // fewer sampled actions and a smaller batch keep the test fast
  config.seed = 3;
  Cql learner(config, 2, 1, StateNormalizer::fit(data_scaled));
  const LqrOutcome out = train_and_evaluate(learner, lqr, data_scaled, 6000, 128, 13);
  expect_near_optimal(out);
}

}  // namespace
}  // namespace hipode::nn

namespace hipode::nn {
namespace {

// A learner resumed from a checkpoint continues exactly as the uninterrupted one.
template <typename LearnerT, typename ConfigT>
void expect_bit_exact_resume(ConfigT config, const TransitionDataset& data, const std::string& tag) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("hipode_learner_" + tag + std::to_string(::getpid()) + ".ckpt"))
          .string();
  const StateNormalizer normalizer = StateNormalizer::fit(data);
  LearnerT original(config, 2, 1, normalizer);
  Rng rng(5);
  Batch batch;
  for (int i = 0; i < 5; ++i) {
    sample_batch(data, normalizer, 64, rng, batch);
    original.train_step(batch);
  }
  original.save(path);
  config.seed += 100;  // different init: everything must come from the file
  LearnerT resumed(config, 2, 1, StateNormalizer::identity(2));
  resumed.load(path);
  for (int i = 0; i < 3; ++i) {
    sample_batch(data, normalizer, 64, rng, batch);
    EXPECT_EQ(original.train_step(batch), resumed.train_step(batch)) << tag << " step " << i;
  }
  Matrix obs(2, 3), a, b;
  obs << 0.1f, -0.2f, 0.3f, 0.0f, 0.05f, -0.1f;
  original.act(obs, a);
  resumed.act(obs, b);
  EXPECT_EQ(a, b);

  // A learner of another shape refuses the file, naming it and the tensor.
  LearnerT other(config, 3, 1, StateNormalizer::identity(3));
  try {
    other.load(path);
    ADD_FAILURE() << "loading a 2-D checkpoint into a 3-D learner succeeded";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("expected"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(LearnerCheckpoint, ResumeIsBitExact) {
  testing::PointMassLqr lqr;
  Rng rng(3);
  const TransitionDataset data = lqr.make_dataset(rng, 10, 20, 0.5, 0.3);
  Td3BcConfig td3;
  td3.actor_hidden = td3.critic_hidden = {16, 16};
  expect_bit_exact_resume<Td3Bc>(td3, data, "td3_bc");
  IqlConfig iql;
  iql.hidden = {16, 16};
  expect_bit_exact_resume<Iql>(iql, data, "iql");
  CqlConfig cql;
  cql.actor_hidden = cql.critic_hidden = {16, 16};
  expect_bit_exact_resume<Cql>(cql, data, "cql");
}

// The bits a seed trains to. Every build of at least AVX2 + FMA (x86-64-v3, x86-64-v4, native)
// must reproduce them: the kernels (gemm_test.cpp) and sums and transcendentals
// (portable_math_test.cpp) define one arithmetic whatever the vector width, and this holds the
// result, so a difference between two builds or two machines fails here and not in an experiment
// whose records no longer match. A deliberate change of the arithmetic changes these digests: then
// records made before it are of another arithmetic (docs/evidence.md, "Reproducibility"), and the
// digests below are replaced by the ones the failure prints. Sanitized builds (deploy/test.sh
// --sanitize) compute the same bits too.
template <typename LearnerT, typename ConfigT>
std::uint64_t training_digest(ConfigT config, const TransitionDataset& data, int steps) {
  const StateNormalizer normalizer = StateNormalizer::fit(data);
  LearnerT learner(config, 2, 1, normalizer);
  Rng rng(11);
  Batch batch;
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the bytes of every metric and action
  auto mix = [&h](const void* p, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<const unsigned char*>(p)[i]) * 1099511628211ull;
  };
  for (int i = 0; i < steps; ++i) {
    sample_batch(data, normalizer, 300, rng, batch);  // 300: the dW products sum two depth chunks
    for (const Metrics::Entry& e : learner.train_step(batch)) {
      mix(e.name, std::strlen(e.name));
      mix(&e.value, sizeof e.value);
    }
  }
  Matrix obs(2, 41), actions;
  for (long j = 0; j < obs.cols(); ++j) obs.col(j) << -1.0f + 0.05f * static_cast<float>(j), 0.3f;
  learner.act(obs, actions);
  mix(actions.data(), sizeof(float) * actions.size());
  return h;
}

#if defined(__AVX2__) && defined(__FMA__)
TEST(LearnerReproducibility, ASeedTrainsToTheSameBitsOnEveryBuild) {
  testing::PointMassLqr lqr;
  Rng rng(3);
  const TransitionDataset data = lqr.make_dataset(rng, 20, 30, 0.5, 0.3);
  // Widths that fill whole register tiles and leave partial ones on both vector widths.
  Td3BcConfig td3;
  td3.actor_hidden = td3.critic_hidden = {64, 48};
  IqlConfig iql;
  iql.hidden = {64, 48};
  CqlConfig cql;
  cql.actor_hidden = cql.critic_hidden = {48, 40};
  const std::uint64_t digests[3] = {training_digest<Td3Bc>(td3, data, 20), training_digest<Iql>(iql, data, 20),
                                    training_digest<Cql>(cql, data, 4)};
  const std::uint64_t expected[3] = {0xcc623f496eae1919ull, 0xb711310a5506f472ull, 0xc2c75e8149c6509cull};
  const char* names[3] = {"TD3+BC", "IQL", "CQL"};
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(digests[i], expected[i]) << names[i] << " trained to other bits on this build (" << HIPODE_BUILD_ISA
                                       << "): digest 0x" << std::hex << digests[i] << "ull";
}
#endif

// A step's metrics: in name order (as std::map listed them, so metrics.jsonl and the learner
// report read as before), a name set twice holds its last value, too many names are an error.
TEST(LearnerMetrics, ListInNameOrderAndRefuseMoreThanTheirCapacity) {
  Metrics metrics;
  EXPECT_TRUE(metrics.empty());
  metrics["q1_mean"] = 3.0;
  metrics["critic_loss"] = 1.0;
  metrics["lambda"] = 2.0;
  metrics["actor_loss"] = 4.0;
  metrics["critic_loss"] = 5.0;
  std::vector<std::string> names;
  std::vector<double> values;
  for (const auto& [name, value] : metrics) {
    names.emplace_back(name);
    values.push_back(value);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"actor_loss", "critic_loss", "lambda", "q1_mean"}));
  EXPECT_EQ(values, (std::vector<double>{4.0, 5.0, 2.0, 3.0}));
  EXPECT_EQ(metrics.value_or("lambda", -1.0), 2.0);
  EXPECT_EQ(metrics.value_or("alpha", -1.0), -1.0);
  static const char* const kNames[] = {"a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k", "l", "m", "n", "o", "p"};
  Metrics full;
  for (const char* name : kNames) full[name] = 1.0;
  EXPECT_EQ(full.size(), Metrics::kCapacity);
  EXPECT_THROW(full["q"], std::length_error);
}

}  // namespace
}  // namespace hipode::nn
