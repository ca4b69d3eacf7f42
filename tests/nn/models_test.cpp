// Composite models: gradients of every parameter (and of the action inputs) against
// central finite differences, with the stochastic noise held fixed.
#include "nn/models.hpp"

#include <gtest/gtest.h>

#include "grad_check.hpp"

namespace hipode::nn {
namespace {

using testing::check_gradient;
using testing::GradCheckOptions;
using testing::project;
using testing::Signature;

void append_masks(Signature& s, const MlpWorkspace& ws) {
  for (std::size_t l = 0; l + 1 < ws.out.size(); ++l)
    for (Eigen::Index i = 0; i < ws.out[l].size(); ++i) s.push_back(ws.out[l].data()[i] > 0);
}

Matrix randn(Rng& rng, int rows, int cols, float scale = 1.0f) {
  Matrix m(rows, cols);
  rng.fill_normal(m);
  return scale * m;
}

void expect_grad_ok(Parameters& params, const std::function<double()>& loss, const std::function<Signature()>& sig,
                    Rng& rng, const char* label) {
  GradCheckOptions opt;
  opt.max_coords = 80;
  auto res = check_gradient(params.values().data(), params.grads().data(), params.values().size(), loss, sig, rng,
                            opt, label);
  EXPECT_TRUE(res.ok(opt)) << label << ": " << res.report << " checked " << res.checked << " skipped "
                           << res.skipped;
}

TEST(Models, DeterministicActorGradient) {
  Rng rng(31);
  ParamLayout layout;
  DeterministicActor actor(4, 2, {8, 8}, 2.0f, layout);
  Parameters params(layout);
  actor.init(params, rng);
  ActorWorkspace ws;
  Matrix obs = randn(rng, 4, 5), r = randn(rng, 2, 5);
  auto loss = [&] { return project(actor.forward(params, ws, obs), r); };
  loss();
  EXPECT_LE(ws.action.cwiseAbs().maxCoeff(), 2.0f);
  params.zero_grad();
  actor.backward(params, ws, r);
  expect_grad_ok(params, loss, [&] { Signature s; append_masks(s, ws.mlp); return s; }, rng, "actor");
}

TEST(Models, TwinCriticGradientIncludingActionInput) {
  Rng rng(32);
  ParamLayout layout;
  TwinCritic critic(4, 2, {0, {8, 8}, 0}, layout);
  Parameters params(layout);
  critic.init(params, rng);
  TwinCriticWorkspace ws;
  Matrix obs = randn(rng, 4, 6), act = randn(rng, 2, 6);
  RowVector r1 = randn(rng, 1, 6), r2 = randn(rng, 1, 6);
  auto loss = [&] {
    critic.forward(params, ws, obs, act);
    return project(critic.q_value(ws, 0), r1) + project(critic.q_value(ws, 1), r2);
  };
  auto sig = [&] { Signature s; append_masks(s, ws.q[0]); append_masks(s, ws.q[1]); return s; };
  loss();
  params.zero_grad();
  Matrix daction;
  critic.backward(params, ws, r1, r2, &daction);
  expect_grad_ok(params, loss, sig, rng, "critic");
  GradCheckOptions opt;
  auto res = check_gradient(act.data(), daction.data(), act.size(), loss, sig, rng, opt, "action");
  EXPECT_TRUE(res.ok(opt)) << res.report;
  // The two critics are different networks (independent init).
  EXPECT_GT((critic.q_value(ws, 0) - critic.q_value(ws, 1)).norm(), 1e-3f);
}

TEST(Models, TanhGaussianPolicyGradientThroughSampleAndLogProb) {
  Rng rng(33);
  ParamLayout layout;
  TanhGaussianPolicy policy(3, 2, {8, 8}, {1.5f, -20.0f, 2.0f, -1.0f}, layout);
  Parameters params(layout);
  policy.init(params, rng);
  TanhGaussianWorkspace ws;
  Matrix obs = randn(rng, 3, 7), noise = randn(rng, 2, 7), r = randn(rng, 2, 7);
  RowVector w = randn(rng, 1, 7);
  auto loss = [&] {
    policy.sample(params, ws, obs, noise);
    return project(ws.action, r) + project(ws.log_prob, w);
  };
  loss();
  params.zero_grad();
  policy.backward(params, ws, r, w);
  expect_grad_ok(params, loss, [&] { Signature s; append_masks(s, ws.mlp); return s; }, rng, "tanh_gaussian");
}

TEST(Models, TanhGaussianLogProbMatchesChangeOfVariables) {
  Rng rng(34);
  ParamLayout layout;
  TanhGaussianPolicy policy(3, 1, {8}, {1.0f, -20.0f, 2.0f, 0.0f}, layout);
  Parameters params(layout);
  policy.init(params, rng);
  TanhGaussianWorkspace ws;
  Matrix obs = randn(rng, 3, 4), noise = randn(rng, 1, 4);
  policy.sample(params, ws, obs, noise);
  for (int c = 0; c < 4; ++c) {
    const double mean = ws.mlp.out.back()(0, c), log_std = ws.log_std(0, c), u = ws.pre_tanh(0, c);
    const double normal = -0.5 * std::pow((u - mean) / std::exp(log_std), 2) - log_std - 0.5 * std::log(2 * M_PI);
    const double expected = normal - std::log(1 - std::pow(std::tanh(u), 2));
    EXPECT_NEAR(ws.log_prob(c), expected, 1e-4);
  }
}

TEST(Models, GaussianPolicyGradient) {
  Rng rng(35);
  ParamLayout layout;
  GaussianPolicy policy(3, 2, {8, 8}, layout);
  Parameters params(layout);
  policy.init(params, rng);
  params.value(layout.find("policy.log_std")) << -0.3f, 0.2f;
  GaussianPolicyWorkspace ws;
  Matrix obs = randn(rng, 3, 6), actions = randn(rng, 2, 6, 0.5f);
  RowVector w = randn(rng, 1, 6);
  auto loss = [&] { return project(policy.log_prob(params, ws, obs, actions), w); };
  loss();
  params.zero_grad();
  policy.backward(params, ws, actions, w);
  expect_grad_ok(params, loss, [&] { Signature s; append_masks(s, ws.mlp); return s; }, rng, "gaussian");
  EXPECT_NE(params.grad(layout.find("policy.log_std")).norm(), 0.0f);
}

TEST(Models, CvaeGradientOfReconstructionPlusKl) {
  Rng rng(36);
  ParamLayout layout;
  CvaeSpec spec;
  spec.obs_dim = 4;
  spec.act_dim = 2;
  spec.latent_dim = 4;
  spec.hidden = {10, 10};
  Cvae vae(spec, layout);
  Parameters params(layout);
  vae.init(params, rng);
  CvaeWorkspace ws;
  Matrix obs = randn(rng, 4, 6), act = randn(rng, 2, 6, 0.5f), noise = randn(rng, 4, 6);
  auto loss = [&] { return vae.loss(params, ws, obs, act, noise, false).total; };
  auto sig = [&] { Signature s; append_masks(s, ws.encoder); append_masks(s, ws.decoder); return s; };
  params.zero_grad();
  const CvaeLosses l = vae.loss(params, ws, obs, act, noise, true);
  EXPECT_GT(l.kl, 0.0);
  EXPECT_NEAR(l.total, l.recon + 0.5 * l.kl, 1e-9);
  expect_grad_ok(params, loss, sig, rng, "cvae");
  // Prior samples are clipped to +-0.5 before decoding (BCQ).
  vae.decode(params, ws, obs, 10.0f * noise);
  EXPECT_LE(ws.z.cwiseAbs().maxCoeff(), 0.5f);
}

TEST(Models, EnsembleGaussianNllGradient) {
  Rng rng(37);
  ParamLayout layout;
  EnsembleSpec spec;
  spec.members = 3;
  spec.input_dim = 5;
  spec.output_dim = 3;
  spec.hidden = {8, 8};
  EnsembleMlp ensemble(spec, layout);
  Parameters params(layout);
  ensemble.init(params, rng);
  EnsembleWorkspace ws;
  std::vector<Matrix> inputs, targets;
  for (int k = 0; k < 3; ++k) {
    inputs.push_back(randn(rng, 5, 6));
    targets.push_back(randn(rng, 3, 6));
  }
  auto loss = [&] { return ensemble.nll(params, ws, inputs, targets, false); };
  auto sig = [&] { Signature s; for (auto& w : ws.mlp) append_masks(s, w); return s; };
  params.zero_grad();
  ensemble.nll(params, ws, inputs, targets, true);
  expect_grad_ok(params, loss, sig, rng, "ensemble");
  for (int k = 0; k < 3; ++k) {
    EXPECT_LE(ws.log_std[k].maxCoeff(), spec.max_log_std);
    EXPECT_GE(ws.log_std[k].minCoeff(), spec.min_log_std);
  }
}

}  // namespace
}  // namespace hipode::nn
