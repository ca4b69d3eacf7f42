// CABI (augmenters/cabi/cabi.cpp) through the method registry, on the point mass of
// tests/nn/point_mass_lqr.hpp, whose dynamics are exact and known (s' = A s + B a): the double
// check keeps the imagined transitions that obey them best, both directions contribute, the
// rewards are the true ones, a checkpoint resumes bit-exactly, and wrong settings are named.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "method.hpp"
#include "nn/checkpoint.hpp"
#include "point_mass_lqr.hpp"
#include "support/scratch_dir.hpp"

namespace hipode::augment {
namespace {

using nn::testing::PointMassLqr;

struct Problem {
  PointMassLqr lqr;
  nn::TransitionDataset data;
  Problem() {
    nn::Rng rng(7);
    data = lqr.make_dataset(rng, 150, 40, 0.4, 0.5);
  }
  // Mean |s' - (A s + B a)| of `b`, relative to the data's mean step |s' - s|.
  double dynamics_error(const SyntheticBatch& b) const {
    double step = 0, err = 0;
    for (size_t i = 0; i < data.size(); ++i)
      step += (Eigen::Vector2d(data.next_obs[2 * i], data.next_obs[2 * i + 1]) -
               Eigen::Vector2d(data.obs[2 * i], data.obs[2 * i + 1])).norm();
    step /= double(data.size());
    for (size_t i = 0; i < b.data.size(); ++i) {
      const Eigen::Vector2d s(b.data.obs[2 * i], b.data.obs[2 * i + 1]);
      const Eigen::Vector2d s2(b.data.next_obs[2 * i], b.data.next_obs[2 * i + 1]);
      err += (s2 - lqr.step(s, b.data.actions[i])).norm();
    }
    return err / double(std::max<size_t>(b.data.size(), 1)) / step;
  }
};

MethodOptions small_options() {
  MethodOptions o;
  o.train_steps = 3000;
  o.batch_size = 128;
  o.seed = 3;
  o.max_action = 2.0f;
  o.settings = {{"members", "3"}, {"model-hidden", "64,64"}, {"vae-hidden", "64,64"}, {"termination-hidden", "32"}};
  return o;
}

std::unique_ptr<SyntheticMethod> trained(const Problem& p, MethodOptions o) {
  auto m = make_method("cabi", o, p.data);
  while (!m->trained()) m->train_step();
  m->calibrate();
  return m;
}

TEST(Cabi, TheDoubleCheckKeepsTheTransitionsThatObeyTheTrueDynamics) {
  const Problem p;
  MethodOptions all = small_options();
  all.settings.emplace_back("keep-fraction", "1");
  MethodOptions checked = small_options();  // keeps the closest 25% of each direction
  SyntheticBatch everything, kept;
  trained(p, all)->generate(0, p.data.size(), everything);
  const auto cabi = trained(p, checked);
  cabi->generate(0, p.data.size(), kept);
  const double err_all = p.dynamics_error(everything), err_kept = p.dynamics_error(kept);
  const nlohmann::json d = cabi->diagnostics();
  std::printf("dynamics error / mean step: %.4f kept by the double check (%zu), %.4f of all imagined (%zu); %s\n",
              err_kept, kept.data.size(), err_all, everything.data.size(), cabi->summary().c_str());
  // Both directions, a quarter of each: half a synthetic transition per real one.
  EXPECT_EQ(everything.data.size(), 2 * p.data.size());
  EXPECT_NEAR(double(kept.data.size()), 0.5 * double(p.data.size()), 2.0);
  EXPECT_GT(d.value("accepted_forward", 0), 0);
  EXPECT_GT(d.value("accepted_backward", 0), 0);
  EXPECT_EQ(d.value("accepted", 0) + d.value("rejected", 0), d.value("proposed", -1));
  EXPECT_LT(d.value("check_distance_accepted_mean", 1.0), d.value("check_distance_rejected_mean", 0.0));
  // Learned models of exact linear dynamics: every transition near the truth, the kept ones nearer.
  EXPECT_LT(err_all, 0.05);
  EXPECT_LT(err_kept, 0.8 * err_all);
  // The rewards are the true reward of (s, a) (the data's reward scale is 1 here).
  double rerr = 0, rscale = 0;
  for (size_t i = 0; i < kept.data.size(); ++i) {
    const Eigen::Vector2d s(kept.data.obs[2 * i], kept.data.obs[2 * i + 1]);
    rerr += std::abs(kept.data.rewards[i] - p.lqr.reward(s, kept.data.actions[i]));
    rscale += std::abs(kept.data.rewards[i]);
  }
  EXPECT_LT(rerr, 0.2 * rscale) << "mean |r - r_true| " << rerr / kept.data.size();
  for (int32_t step : kept.step) ASSERT_EQ(step, 0) << "every imagined transition is its own episode";
}

TEST(Cabi, CheckpointResumeIsBitExactAndOtherOptionsAreRefused) {
  const Problem p;
  MethodOptions o = small_options();
  o.train_steps = 300;
  const hipode::testing::ScratchDir dir("hipode_cabi_test");
  const std::string path = dir.file("resume.ckpt");
  auto straight = make_method("cabi", o, p.data);
  auto first = make_method("cabi", o, p.data);
  while (!straight->trained()) straight->train_step();
  while (first->step() < 100) first->train_step();
  first->save(path);
  auto resumed = make_method("cabi", o, p.data);
  resumed->load(path);
  EXPECT_EQ(resumed->step(), 100);
  while (!resumed->trained()) resumed->train_step();
  straight->calibrate();
  resumed->calibrate();
  SyntheticBatch a, b;
  straight->generate(0, 500, a);
  resumed->generate(0, 500, b);
  ASSERT_GT(a.data.size(), 0u);
  EXPECT_EQ(a.data.obs, b.data.obs);
  EXPECT_EQ(a.data.actions, b.data.actions);
  EXPECT_EQ(a.data.rewards, b.data.rewards);
  EXPECT_EQ(a.data.next_obs, b.data.next_obs);
  EXPECT_EQ(a.source_index, b.source_index);

  MethodOptions generation_only = o;
  generation_only.settings.emplace_back("keep-fraction", "0.5");
  EXPECT_NO_THROW(make_method("cabi", generation_only, p.data)->load(path));
  MethodOptions other_models = o;
  other_models.settings.emplace_back("model-hidden", "32,32");
  try {
    make_method("cabi", other_models, p.data)->load(path);
    ADD_FAILURE() << "a checkpoint of other model options was accepted";
  } catch (const nn::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("other cabi options"), std::string::npos) << e.what();
  }
}

TEST(Cabi, WrongSettingsAndInputAreNamed) {
  const Problem p;
  MethodOptions o = small_options();
  o.settings.emplace_back("candidates", "4");  // a HIPODE setting
  try {
    make_method("cabi", o, p.data);
    ADD_FAILURE() << "an unknown setting was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cabi has no setting 'candidates'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("keep-fraction"), std::string::npos) << "lists its settings: " << e.what();
  }
  MethodOptions bad_value = small_options();
  bad_value.settings.emplace_back("keep-fraction", "half");
  EXPECT_THROW(make_method("cabi", bad_value, p.data), std::invalid_argument);
  MethodOptions out_of_range = small_options();
  out_of_range.settings.emplace_back("keep-fraction", "1.5");
  EXPECT_THROW(make_method("cabi", out_of_range, p.data), std::invalid_argument);
  nn::TransitionDataset nan = p.data;
  nan.next_obs[7] = NAN;
  try {
    make_method("cabi", small_options(), nan);
    ADD_FAILURE() << "a NaN was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("next observation of row 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(make_method("no-such-method", small_options(), p.data), std::invalid_argument);
}

}  // namespace
}  // namespace hipode::augment
