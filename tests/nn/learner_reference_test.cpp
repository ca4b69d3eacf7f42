// Learners against PyTorch (llm.c style): data/<learner>_reference_*.ckpt are written by
// make_torch_reference.py running CORL's TD3_BC, ImplicitQLearning and ContinuousCQL. Load the initial state
// (a file written by an independent implementation of the checkpoint format), run the same
// four steps, and compare every weight, target weight and Adam moment with PyTorch's.
#include <gtest/gtest.h>

#include <filesystem>

#include "nn/learners/cql.hpp"
#include "nn/learners/iql.hpp"
#include "nn/learners/td3_bc.hpp"

#ifndef HIPODE_NN_TEST_DATA
#error "HIPODE_NN_TEST_DATA must name tests/nn/data"
#endif

namespace hipode::nn {
namespace {

const std::string kDataDir = HIPODE_NN_TEST_DATA;
constexpr int kObs = 3, kAct = 2, kHidden = 16, kSteps = 4;

Batch read_batch(const CheckpointReader& reader, int index) {
  ParamLayout layout;
  const int obs = layout.add("obs", kObs, 8), act = layout.add("actions", kAct, 8),
            rew = layout.add("rewards", 1, 8), next = layout.add("next_obs", kObs, 8),
            term = layout.add("terminals", 1, 8);
  Parameters block(layout, false);
  reader.read_block("batch" + std::to_string(index), layout, block.values());
  Batch b;
  b.obs = block.value(obs);
  b.actions = block.value(act);
  b.rewards = block.value(rew);
  b.next_obs = block.value(next);
  b.terminals = block.value(term);
  return b;
}

void expect_close(const CheckpointReader& got, const CheckpointReader& want, const std::string& record,
                  const ParamLayout& layout) {
  Vector g, w;
  got.read_block(record, layout, g);
  want.read_block(record, layout, w);
  ASSERT_EQ(g.size(), w.size());
  // Only float summation order differs from PyTorch + OpenBLAS (observed errors ~1e-8);
  // 4 Adam steps move each weight by ~1e-3, so any formula difference exceeds this bound.
  const float max_error = (g - w).cwiseAbs().maxCoeff();
  EXPECT_LT(max_error, 1e-6f + 1e-5f * w.cwiseAbs().maxCoeff()) << record << " differs from PyTorch";
}

TEST(Td3BcReference, FourStepsMatchPytorchCorl) {
  Td3BcConfig config;
  config.policy_noise = 0.0f;  // the reference switches smoothing noise off
  config.actor_hidden = config.critic_hidden = {kHidden, kHidden};
  Td3Bc learner(config, kObs, kAct, StateNormalizer::identity(kObs));
  const std::string init_path = kDataDir + "/td3bc_reference_init.ckpt";
  learner.load(init_path);
  const CheckpointReader init(init_path);
  for (int i = 0; i < kSteps; ++i) learner.train_step(read_batch(init, i));

  const std::string got_path =
      (std::filesystem::temp_directory_path() / ("td3bc_ref_" + std::to_string(::getpid()) + ".ckpt")).string();
  learner.save(got_path);
  const CheckpointReader got(got_path), want(kDataDir + "/td3bc_reference_after.ckpt");
  EXPECT_EQ(got.read_int("actor.adam_step"), want.read_int("actor.adam_step"));
  EXPECT_EQ(got.read_int("critic.adam_step"), want.read_int("critic.adam_step"));
  EXPECT_EQ(got.read_int("total_steps"), want.read_int("total_steps"));

  ParamLayout actor_layout, critic_layout;
  DeterministicActor actor(kObs, kAct, {kHidden, kHidden}, 1.0f, actor_layout);
  TwinCritic critic(kObs, kAct, {0, {kHidden, kHidden}, 0}, critic_layout);
  for (const char* suffix : {".values", ".adam_m", ".adam_v"}) {
    expect_close(got, want, std::string("actor") + suffix, actor_layout);
    expect_close(got, want, std::string("critic") + suffix, critic_layout);
  }
  expect_close(got, want, "actor_target.values", actor_layout);
  expect_close(got, want, "critic_target.values", critic_layout);

  // The comparison must be able to fail: the initial weights are far from the final ones.
  Vector before, after;
  init.read_block("critic.values", critic_layout, before);
  want.read_block("critic.values", critic_layout, after);
  EXPECT_GT((before - after).cwiseAbs().maxCoeff(), 1e-4f);
  std::filesystem::remove(got_path);
}

}  // namespace
}  // namespace hipode::nn

namespace hipode::nn {
namespace {

TEST(IqlReference, FourStepsMatchPytorchCorl) {
  IqlConfig config;
  config.hidden = {kHidden, kHidden};
  config.max_steps = 10;  // as the reference: the cosine schedule moves within four steps
  Iql learner(config, kObs, kAct, StateNormalizer::identity(kObs));
  const std::string init_path = kDataDir + "/iql_reference_init.ckpt";
  learner.load(init_path);
  const CheckpointReader init(init_path);
  for (int i = 0; i < kSteps; ++i) learner.train_step(read_batch(init, i));

  const std::string got_path =
      (std::filesystem::temp_directory_path() / ("iql_ref_" + std::to_string(::getpid()) + ".ckpt")).string();
  learner.save(got_path);
  const CheckpointReader got(got_path), want(kDataDir + "/iql_reference_after.ckpt");
  ParamLayout actor_layout, q_layout, v_layout;
  GaussianPolicy actor(kObs, kAct, {kHidden, kHidden}, actor_layout);
  TwinCritic q(kObs, kAct, {0, {kHidden, kHidden}, 0}, q_layout);
  Mlp v({kObs, {kHidden, kHidden}, 1}, v_layout, "v.");
  for (const char* suffix : {".values", ".adam_m", ".adam_v"}) {
    expect_close(got, want, std::string("actor") + suffix, actor_layout);
    expect_close(got, want, std::string("q") + suffix, q_layout);
    expect_close(got, want, std::string("v") + suffix, v_layout);
  }
  expect_close(got, want, "q_target.values", q_layout);
  for (const char* name : {"actor.adam_step", "q.adam_step", "v.adam_step"})
    EXPECT_EQ(got.read_int(name), want.read_int(name)) << name;

  Vector before, after;
  init.read_block("actor.values", actor_layout, before);
  want.read_block("actor.values", actor_layout, after);
  EXPECT_GT((before - after).cwiseAbs().maxCoeff(), 1e-4f);
  std::filesystem::remove(got_path);
}

}  // namespace
}  // namespace hipode::nn

namespace hipode::nn {
namespace {

constexpr int kCqlActions = 3;

CqlNoise read_cql_noise(const CheckpointReader& reader, int index) {
  ParamLayout layout;
  const int m = 8 * kCqlActions;
  const int policy = layout.add("policy", kAct, 8), next_policy = layout.add("next_policy", kAct, 8),
            current = layout.add("current", kAct, m), next = layout.add("next", kAct, m),
            random_actions = layout.add("random_actions", kAct, m);
  Parameters block(layout, false);
  reader.read_block("noise" + std::to_string(index), layout, block.values());
  return {block.value(policy), block.value(next_policy), block.value(current), block.value(next),
          block.value(random_actions)};
}

TEST(CqlReference, FourStepsMatchPytorchCorl) {
  CqlConfig config;
  config.actor_hidden = config.critic_hidden = {kHidden, kHidden};
  config.cql_n_actions = kCqlActions;
  config.policy_lr = 1e-3f;  // as the reference: large enough that four actor steps show
  Cql learner(config, kObs, kAct, StateNormalizer::identity(kObs));
  const std::string init_path = kDataDir + "/cql_reference_init.ckpt";
  learner.load(init_path);
  const CheckpointReader init(init_path);
  for (int i = 0; i < kSteps; ++i) learner.train_step(read_batch(init, i), read_cql_noise(init, i));

  const std::string got_path =
      (std::filesystem::temp_directory_path() / ("cql_ref_" + std::to_string(::getpid()) + ".ckpt")).string();
  learner.save(got_path);
  const CheckpointReader got(got_path), want(kDataDir + "/cql_reference_after.ckpt");
  ParamLayout actor_layout, critic_layout, alpha_layout;
  TanhGaussianPolicy actor(kObs, kAct, {kHidden, kHidden}, {}, actor_layout);
  TwinCritic critic(kObs, kAct, {0, {kHidden, kHidden}, 0}, critic_layout);
  alpha_layout.add("log_alpha", 1, 1);
  for (const char* suffix : {".values", ".adam_m", ".adam_v"}) {
    expect_close(got, want, std::string("actor") + suffix, actor_layout);
    expect_close(got, want, std::string("critic") + suffix, critic_layout);
    expect_close(got, want, std::string("log_alpha") + suffix, alpha_layout);
  }
  expect_close(got, want, "critic_target.values", critic_layout);

  Vector before, after;
  init.read_block("actor.values", actor_layout, before);
  want.read_block("actor.values", actor_layout, after);
  EXPECT_GT((before - after).cwiseAbs().maxCoeff(), 1e-3f);
  std::filesystem::remove(got_path);
}

}  // namespace
}  // namespace hipode::nn
