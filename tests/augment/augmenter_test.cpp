// The HIPODE augmenter on a system whose dynamics and value are known exactly: the
// point mass of tests/nn/point_mass_lqr.hpp (s' = A s + B a, r = -(s'Qs + R a^2), optimal
// value V*(s) = -s'Ps from the discounted Riccati equation). Data: a timid, noisy
// controller. One trained augmenter is shared by the tests of this suite.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numeric>

#include "actors/rollout.hpp"
#include "hipode/hipode_augmenter.hpp"
#include "hipode/task_model.hpp"
#include "point_mass_lqr.hpp"
#include "support/scratch_dir.hpp"
#include "tasks/task.hpp"

namespace hipode::augment {
namespace {

using nn::testing::PointMassLqr;

struct Lqr {
  PointMassLqr lqr;
  nn::TransitionDataset data;
  Lqr() {
    nn::Rng rng(7);
    data = lqr.make_dataset(rng, 150, 40, 0.4, 0.5);
  }
  Eigen::Vector2d s(const float* x) const { return {x[0], x[1]}; }
  double true_value(const float* x) const {
    const Eigen::Vector2d v = s(x);
    return -v.dot(lqr.P * v);
  }
};

HipodeConfig small_config() {
  HipodeConfig c;
  c.cvae_hidden = {128, 128};
  c.value_hidden = {64, 64};
  c.inverse_hidden = {64, 64};
  c.forward_hidden = {64, 64};
  c.reward_hidden = {64, 64};
  c.forward_members = 3;
  c.batch_size = 128;
  c.train_steps = 3000;
  c.discount = 0.9f;  // the LQR problem's
  c.max_action = 2.0f;
  c.seed = 3;
  return c;
}

class LqrAugmenter : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    problem_ = new Lqr();
    augmenter_ = new Augmenter(small_config(), problem_->data);
    while (!augmenter_->trained()) augmenter_->train_step();
    augmenter_->calibrate();
  }
  static void TearDownTestSuite() {
    delete augmenter_;
    delete problem_;
  }
  static Lqr* problem_;
  static Augmenter* augmenter_;
};
Lqr* LqrAugmenter::problem_ = nullptr;
Augmenter* LqrAugmenter::augmenter_ = nullptr;

TEST_F(LqrAugmenter, SyntheticTransitionsObeyTheTrueDynamics) {
  const Lqr& p = *problem_;
  double step = 0;
  for (size_t i = 0; i < p.data.size(); ++i) step += (p.s(&p.data.next_obs[2 * i]) - p.s(&p.data.obs[2 * i])).norm();
  step /= p.data.size();
  // Mean distance of synthetic s' from the true A s + B a, relative to a real step |s' - s|.
  auto dynamics_error = [&](bool forward_check, SyntheticBatch& out) {
    augmenter_->set_forward_check(forward_check);
    augmenter_->generate(0, p.data.size(), out);
    double err = 0;
    for (size_t i = 0; i < out.data.size(); ++i) {
      const Eigen::Vector2d s = p.s(&out.data.obs[2 * i]), s2 = p.s(&out.data.next_obs[2 * i]);
      err += (s2 - p.lqr.step(s, out.data.actions[i])).norm();
    }
    return err / std::max<size_t>(out.data.size(), 1) / step;
  };
  SyntheticBatch checked, unchecked;
  const double with_check = dynamics_error(true, checked);
  const double without_check = dynamics_error(false, unchecked);
  augmenter_->set_forward_check(true);
  std::printf("mean |s'_synthetic - (A s + B a)| / mean |s' - s|: %.4f with the forward check (%zu of %zu accepted), "
              "%.4f without\n", with_check, checked.data.size(), p.data.size(), without_check);
  // The dynamics are deterministic, so F is nearly exact and its threshold tight: only
  // CVAE proposals the inverse model can realise pass.
  ASSERT_GT(checked.data.size(), p.data.size() / 20);
  EXPECT_EQ(unchecked.data.size(), p.data.size());
  EXPECT_LT(with_check, 0.05);
  EXPECT_LT(with_check, 0.5 * without_check);
  // The synthetic rewards match the true reward of (s, a).
  double rerr = 0, rscale = 0;
  for (size_t i = 0; i < checked.data.size(); ++i) {
    rerr += std::abs(checked.data.rewards[i] - p.lqr.reward(p.s(&checked.data.obs[2 * i]), checked.data.actions[i]));
    rscale += std::abs(checked.data.rewards[i]);
  }
  std::printf("mean |r_synthetic - r_true| = %.5f (mean |r| %.5f)\n", rerr / checked.data.size(),
              rscale / checked.data.size());
  EXPECT_LT(rerr, 0.2 * rscale);
}

TEST_F(LqrAugmenter, SelectedNextStatesHaveHigherTrueValueThanTheData) {
  const Lqr& p = *problem_;
  auto mean_gain = [&](Selection selection) {
    augmenter_->set_selection(selection);
    SyntheticBatch out;
    augmenter_->generate(0, p.data.size(), out);
    double gain = 0;
    for (size_t i = 0; i < out.data.size(); ++i) {
      const auto src = static_cast<size_t>(out.source_index[i]);
      gain += p.true_value(&out.data.next_obs[2 * i]) - p.true_value(&p.data.next_obs[2 * src]);
    }
    return gain / out.data.size();
  };
  const double argmax = mean_gain(Selection::kArgmaxValue);
  const double random = mean_gain(Selection::kRandom);
  augmenter_->set_selection(Selection::kArgmaxValue);
  double scale = 0;
  for (size_t i = 0; i < p.data.size(); ++i) scale += std::abs(p.true_value(&p.data.next_obs[2 * i]));
  scale /= p.data.size();
  std::printf("true value gain over the data's s': argmax V %+.5f, random candidate (NoV) %+.5f, |V*| %.5f\n", argmax,
              random, scale);
  EXPECT_GT(argmax, 0.0);
  EXPECT_GT(argmax, random + 0.02 * scale);
}

TEST_F(LqrAugmenter, ForwardCheckRejectsPerturbedActions) {
  const Lqr& p = *problem_;
  const Eigen::Index n = static_cast<Eigen::Index>(p.data.size());
  const nn::ConstMatrixMap s(p.data.obs.data(), 2, n), s2(p.data.next_obs.data(), 2, n), a(p.data.actions.data(), 1, n);
  const nn::RowVector real = augmenter_->forward_error(s, a, s2);
  nn::Matrix perturbed = a;
  for (Eigen::Index i = 0; i < n; ++i) perturbed(0, i) += (i % 2 ? 0.6f : -0.6f);
  const nn::RowVector bad = augmenter_->forward_error(s, perturbed, s2);
  double accepted_real = 0, rejected_bad = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    accepted_real += augmenter_->forward_accepts(real(i));
    rejected_bad += !augmenter_->forward_accepts(bad(i));
  }
  std::printf("threshold %.4f: real transitions accepted %.3f, action +-0.6 rejected %.3f\n",
              augmenter_->diagnostics().forward_threshold, accepted_real / n, rejected_bad / n);
  EXPECT_GT(accepted_real / n, 0.8);  // the threshold is the 90% quantile of held-out error
  EXPECT_GT(rejected_bad / n, 0.9);
}

TEST(Augmenter, NegativeSamplingLowersValueOutOfDistribution) {
  Lqr p;
  auto trained = [&](NegativeSampling negatives) {
    HipodeConfig c = small_config();
    c.method = Method::kRepeat;  // trains V only
    c.negatives = negatives;
    auto a = std::make_unique<Augmenter>(c, p.data);
    while (!a->trained()) a->train_step();
    return a;
  };
  auto with = trained(NegativeSampling::kGaussian);
  auto without = trained(NegativeSampling::kNone);
  const Eigen::Index n = static_cast<Eigen::Index>(p.data.size());
  const nn::Matrix s = nn::ConstMatrixMap(p.data.obs.data(), 2, n);
  // Out of distribution: dataset states pushed 3 state-stds away in a random direction.
  nn::Rng rng(11);
  const Eigen::Vector2f std = ((s.colwise() - s.rowwise().mean()).rowwise().squaredNorm() / float(n)).cwiseSqrt();
  nn::Matrix ood = s;
  for (Eigen::Index i = 0; i < n; ++i) {
    const float angle = rng.uniform(0.0f, 6.2831853f);
    ood(0, i) += 3.0f * std(0) * std::cos(angle);
    ood(1, i) += 3.0f * std(1) * std::sin(angle);
  }
  const double ood_with = with->value(ood).mean(), ood_without = without->value(ood).mean();
  const double data_with = with->value(s).mean(), data_without = without->value(s).mean();
  std::printf("mean V: data %.4f (with negatives) vs %.4f (without); 3-std OOD %.4f vs %.4f\n", data_with, data_without,
              ood_with, ood_without);
  EXPECT_LT(ood_with, ood_without - 0.1 * std::abs(ood_without));
  EXPECT_LT(std::abs(data_with - data_without), std::abs(ood_with - ood_without));
}

TEST(Augmenter, CheckpointResumeIsBitExact) {
  Lqr p;
  HipodeConfig c = small_config();
  c.train_steps = 400;
  const hipode::testing::ScratchDir dir("hipode_augmenter_test");
  const std::string path = dir.file("resume.ckpt");
  Augmenter straight(c, p.data);
  Augmenter first(c, p.data);
  while (!straight.trained()) straight.train_step();
  while (first.step() < 200) first.train_step();
  first.save(path);
  Augmenter resumed(c, p.data);
  resumed.load(path);
  EXPECT_EQ(resumed.step(), 200);
  while (!resumed.trained()) resumed.train_step();
  straight.calibrate();
  resumed.calibrate();
  SyntheticBatch a, b;
  straight.generate(0, 500, a);
  resumed.generate(0, 500, b);
  ASSERT_EQ(a.data.size(), b.data.size());
  EXPECT_EQ(a.data.obs, b.data.obs);
  EXPECT_EQ(a.data.actions, b.data.actions);
  EXPECT_EQ(a.data.rewards, b.data.rewards);
  EXPECT_EQ(a.data.next_obs, b.data.next_obs);

  // Another configuration or other data is refused, with what differs named.
  HipodeConfig other = c;
  other.candidates = 3;  // generation-only: accepted
  EXPECT_NO_THROW(Augmenter(other, p.data).load(path));
  other.value_hidden = {32, 32};
  try {
    Augmenter(other, p.data).load(path);
    ADD_FAILURE() << "a checkpoint of other model options was accepted";
  } catch (const nn::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("other model options"), std::string::npos) << e.what();
  }
  nn::TransitionDataset shifted = p.data;
  shifted.rewards[0] += 1.0f;
  try {
    Augmenter(c, shifted).load(path);
    ADD_FAILURE() << "a checkpoint of other data was accepted";
  } catch (const nn::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("other data"), std::string::npos) << e.what();
  }
}

TEST(Augmenter, ConfigJsonRoundTripsAndRefusesWhatItCannotRead) {
  HipodeConfig c = small_config();
  c.method = Method::kStateNoise;
  c.selection = Selection::kRandom;
  c.negatives = NegativeSampling::kUniform;
  c.value_target = ValueTarget::kTd;
  c.termination = Source::kTask;
  c.forward_check = false;
  c.prior_clip = 0.75f;
  c.train_steps = 123456789012;
  c.seed = 18446744073709551557ull;
  const nlohmann::json j = config_json(c);
  const HipodeConfig back = config_from_json(j);
  EXPECT_EQ(config_json(back), j);
  EXPECT_EQ(config_hash(back, 11, 3), config_hash(c, 11, 3));
  EXPECT_EQ(back.seed, c.seed);
  auto refused = [&](nlohmann::json bad, const std::string& what) {
    try {
      config_from_json(bad);
      ADD_FAILURE() << "accepted: " << bad.dump();
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  nlohmann::json missing = j;
  missing.erase("expectile");
  refused(missing, "no key 'expectile'");
  nlohmann::json unknown = j;
  unknown["expectille"] = 0.7;
  refused(unknown, "unknown key 'expectille'");
  nlohmann::json mistyped = j;
  mistyped["candidates"] = "ten";
  refused(mistyped, "'candidates' is \"ten\", of the wrong type");
  nlohmann::json bad_word = j;
  bad_word["selection"] = "best";
  refused(bad_word, "unknown selection 'best'");
  refused(nlohmann::json::array(), "not a JSON object");
}

// propose() draws the candidates generation chooses from: a twin (same config, data and steps,
// so the same RNG state) proposes for the same states, and argmax V of its candidates is
// exactly the next state generation kept.
TEST(Augmenter, ProposeDrawsTheCandidatesGenerationSelectsFrom) {
  Lqr p;
  HipodeConfig c = small_config();
  c.train_steps = 200;
  c.forward_check = false;
  Augmenter generating(c, p.data), proposing(c, p.data);
  while (!generating.trained()) generating.train_step();
  while (!proposing.trained()) proposing.train_step();
  generating.calibrate();
  proposing.calibrate();
  const std::size_t m = 40;
  SyntheticBatch out;
  generating.generate(0, m, out);
  ASSERT_EQ(out.data.size(), m);
  const nn::Matrix s = Eigen::Map<const nn::Matrix>(p.data.obs.data(), 2, static_cast<Eigen::Index>(m));
  const nn::Matrix cand = proposing.propose(s, c.candidates);
  ASSERT_EQ(cand.cols(), static_cast<Eigen::Index>(m) * c.candidates);
  const nn::RowVector v = proposing.value(cand);
  for (std::size_t i = 0; i < m; ++i) {
    Eigen::Index best = 0;
    for (int k = 1; k < c.candidates; ++k)
      if (v(static_cast<Eigen::Index>(i) * c.candidates + k) > v(static_cast<Eigen::Index>(i) * c.candidates + best))
        best = k;
    const auto col = static_cast<Eigen::Index>(i) * c.candidates + best;
    EXPECT_EQ(out.data.next_obs[2 * i], cand(0, col)) << i;
    EXPECT_EQ(out.data.next_obs[2 * i + 1], cand(1, col)) << i;
  }
  EXPECT_THROW(proposing.propose(s, 0), std::invalid_argument);
}

TEST(Augmenter, BadInputIsNamed) {
  Lqr p;
  nn::TransitionDataset bad = p.data;
  bad.next_obs[2 * 17 + 1] = NAN;
  try {
    Augmenter a(small_config(), bad);
    ADD_FAILURE() << "NaN accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("next observation of row 17 (component 1)"), std::string::npos) << e.what();
  }
  HipodeConfig c = small_config();
  c.reward = Source::kTask;
  EXPECT_THROW(Augmenter(c, p.data), std::invalid_argument);  // no task rule given
  EXPECT_THROW(Augmenter(small_config(), nn::TransitionDataset{2, 1, {}, {}, {}, {}, {}}), std::invalid_argument);
}

TEST(Augmenter, BaselinesRepeatAndStateNoise) {
  Lqr p;
  HipodeConfig c = small_config();
  c.train_steps = 10;
  c.method = Method::kRepeat;
  c.per_state = 2;
  Augmenter repeat(c, p.data);
  while (!repeat.trained()) repeat.train_step();
  SyntheticBatch r;
  repeat.generate(0, 100, r);
  ASSERT_EQ(r.data.size(), 200u);
  for (size_t i = 0; i < 200; ++i) {
    const size_t src = size_t(r.source_index[i]);
    EXPECT_EQ(r.data.obs[2 * i], p.data.obs[2 * src]);
    EXPECT_EQ(r.data.rewards[i], p.data.rewards[src]);
  }
  c.method = Method::kStateNoise;
  c.per_state = 1;
  Augmenter noise(c, p.data);
  SyntheticBatch z;
  noise.generate(0, 100, z);
  ASSERT_EQ(z.data.size(), 100u);
  double moved = 0;
  for (size_t i = 0; i < 100; ++i) {
    moved += std::abs(z.data.obs[2 * i] - p.data.obs[2 * i]);
    // the same noise on s and s': the transition's displacement is kept
    EXPECT_NEAR(z.data.next_obs[2 * i] - z.data.obs[2 * i], p.data.next_obs[2 * i] - p.data.obs[2 * i], 1e-5);
    EXPECT_EQ(z.data.actions[i], p.data.actions[i]);
  }
  EXPECT_GT(moved, 0.0);
}

// The task's rule (--reward/--termination task) on real hopper transitions: termination is
// exact, the reward's velocity proxy close.
TEST(TaskModel, HopperRuleMatchesRecordedTransitions) {
  auto task = tasks::Task::make("hopper");
  data::Dataset d(actors::dataset_shape(*task, false));
  tasks::Episode episode(task);
  const auto policy = actors::uniform_random_policy(*task, 5);
  for (std::uint64_t e = 0; e < 40; ++e) actors::record_episode(episode, 100 + e, policy, d);
  const TrueModel m = task_true_model(*task);
  size_t terminal_mismatch = 0, terminals = 0;
  double err = 0, scale = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    terminals += d.terminals[i];
    terminal_mismatch += m.terminal(d.next_observation(i).data()) != bool(d.terminals[i]);
    err += std::abs(m.reward(d.observation(i).data(), d.action(i).data(), d.next_observation(i).data()) - d.rewards[i]);
    scale += std::abs(d.rewards[i]);
  }
  std::printf("hopper random, %zu transitions: termination mismatches %zu (of %zu terminals), reward mean abs error "
              "%.4f (mean |r| %.4f)\n",
              d.size(), terminal_mismatch, terminals, err / d.size(), scale / d.size());
  EXPECT_GT(terminals, 0u);
  EXPECT_EQ(terminal_mismatch, 0u);
  EXPECT_LT(err / d.size(), 0.15 * scale / d.size());
}

}  // namespace
}  // namespace hipode::augment
