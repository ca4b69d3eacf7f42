// Every layer's backward against central finite differences (tests/nn mirrors common/nn).
#include "nn/layers.hpp"

#include <gtest/gtest.h>

#include "grad_check.hpp"
#include "nn/losses.hpp"
#include "nn/params.hpp"

namespace hipode::nn {
namespace {

using testing::check_gradient;
using testing::GradCheckOptions;
using testing::project;
using testing::Signature;

Matrix random_matrix(Rng& rng, int rows, int cols, float scale = 1.0f) {
  Matrix m(rows, cols);
  rng.fill_normal(m);
  return m * scale;
}

struct LinearFixture {
  ParamLayout layout;
  int w, b;
  Parameters params;
  Matrix in, r, out, dout, din;
  LinearFixture(Rng& rng, int n_in, int n_out, int batch) {
    w = layout.add("w", n_out, n_in);
    b = layout.add("b", n_out, 1);
    params = Parameters(layout);
    rng.fill_normal(params.value(w));
    rng.fill_normal(params.value(b));
    in = random_matrix(rng, n_in, batch);
    r = random_matrix(rng, n_out, batch);
  }
};

// Eigen's product blocking is pinned (layers.hpp), not read from this CPU; and it matters: the same
// deep product blocked for a 48 KiB L1 sums in other blocks and gives other floats.
TEST(EigenBlocking, IsPinnedNotReadFromTheCpuBecauseItChangesTheFloats) {
  EXPECT_EQ(Eigen::l1CacheSize(), kEigenL1Bytes);
  EXPECT_EQ(Eigen::l2CacheSize(), kEigenL2Bytes);
  EXPECT_EQ(Eigen::l3CacheSize(), kEigenL3Bytes);
  Rng rng(3);
  const Matrix W = random_matrix(rng, 64, 1000), in = random_matrix(rng, 1000, 64);
  const Matrix pinned = W * in;
  Eigen::setCpuCacheSizes(48 * 1024, kEigenL2Bytes, kEigenL3Bytes);
  const Matrix other_cpu = W * in;
  Eigen::setCpuCacheSizes(kEigenL1Bytes, kEigenL2Bytes, kEigenL3Bytes);
  const Matrix again = W * in;
  // Eigen's AVX-512 kernel blocks this product alike for both L1 sizes; its AVX2 kernel does not.
  // (The layers use nn/gemm.hpp on both; the pin is for builds below AVX2 + FMA.)
  if (pinned == other_cpu) GTEST_SKIP() << "this build's Eigen kernel blocks this product alike for both L1 sizes";
  EXPECT_GT((pinned - other_cpu).cwiseAbs().maxCoeff(), 0.0f) << "Eigen no longer blocks by L1; the pin may go";
  EXPECT_LT((pinned - other_cpu).cwiseAbs().maxCoeff(), 1e-3f);
  EXPECT_EQ((pinned - again).cwiseAbs().maxCoeff(), 0.0f);
}

TEST(Layers, LinearBackwardMatchesFiniteDifferences) {
  Rng rng(1);
  LinearFixture f(rng, 7, 5, 4);
  auto loss = [&] {
    linear_forward(f.out, f.params.value(f.w), f.params.value(f.b), f.in);
    return project(f.out, f.r);
  };
  loss();
  f.params.zero_grad();
  linear_backward_params(f.params.grad(f.w), f.params.grad(f.b), f.r, f.in);
  linear_backward_input(f.din, f.r, f.params.value(f.w));
  GradCheckOptions opt;
  auto res_p = check_gradient(f.params.values().data(), f.params.grads().data(), f.params.values().size(), loss,
                              nullptr, rng, opt, "params");
  EXPECT_TRUE(res_p.ok(opt)) << res_p.report;
  auto res_x = check_gradient(f.in.data(), f.din.data(), f.in.size(), loss, nullptr, rng, opt, "input");
  EXPECT_TRUE(res_x.ok(opt)) << res_x.report;
}

TEST(Layers, WideLinearUsesKernelPathAndMatchesFiniteDifferences) {
  // Widths >= 16 go through nn/gemm.hpp instead of Eigen; check that path too,
  // including the fused bias+ReLU epilogue and ragged tiles (40 rows, 13 columns).
  Rng rng(10);
  LinearFixture f(rng, 33, 40, 13);
  Matrix relu_out;
  auto loss = [&] {
    linear_relu_forward(relu_out, f.params.value(f.w), f.params.value(f.b), f.in);
    return project(relu_out, f.r);
  };
  auto sig = [&] {
    Signature s;
    for (Eigen::Index i = 0; i < relu_out.size(); ++i) s.push_back(relu_out.data()[i] > 0);
    return s;
  };
  loss();
  Matrix grad = f.r;
  relu_backward(grad, relu_out);
  f.params.zero_grad();
  linear_backward_params(f.params.grad(f.w), f.params.grad(f.b), grad, f.in);
  linear_backward_input(f.din, grad, f.params.value(f.w));
  GradCheckOptions opt;
  opt.max_coords = 200;
  opt.step = 1e-2f;
  auto res_p = check_gradient(f.params.values().data(), f.params.grads().data(), f.params.values().size(), loss, sig,
                              rng, opt, "params");
  EXPECT_TRUE(res_p.ok(opt)) << res_p.report << " skipped " << res_p.skipped;
  auto res_x = check_gradient(f.in.data(), f.din.data(), f.in.size(), loss, sig, rng, opt, "input");
  EXPECT_TRUE(res_x.ok(opt)) << res_x.report << " skipped " << res_x.skipped;
  // And the same products as Eigen.
  Matrix plain;
  linear_forward(plain, f.params.value(f.w), f.params.value(f.b), f.in);
  const Matrix eigen = (f.params.value(f.w) * f.in).colwise() + f.params.value(f.b).col(0);
  EXPECT_LT((plain - eigen).cwiseAbs().maxCoeff(), 1e-4f);
}

TEST(Layers, LinearBackwardAccumulatesIntoParamGrads) {
  Rng rng(2);
  LinearFixture f(rng, 3, 2, 5);
  f.params.zero_grad();
  linear_backward_params(f.params.grad(f.w), f.params.grad(f.b), f.r, f.in);
  const Vector once = f.params.grads();
  linear_backward_params(f.params.grad(f.w), f.params.grad(f.b), f.r, f.in);
  EXPECT_TRUE(f.params.grads().isApprox(2.0f * once));
}

TEST(Layers, FusedLinearReluEqualsLinearThenRelu) {
  Rng rng(3);
  LinearFixture f(rng, 9, 6, 8);
  Matrix fused, plain, relu;
  linear_relu_forward(fused, f.params.value(f.w), f.params.value(f.b), f.in);
  linear_forward(plain, f.params.value(f.w), f.params.value(f.b), f.in);
  relu_forward(relu, plain);
  EXPECT_TRUE(fused.isApprox(relu));
  EXPECT_GT((fused.array() == 0).count(), 0);  // the test exercises the clamp
}

TEST(Layers, ReluBackwardMatchesFiniteDifferences) {
  Rng rng(4);
  Matrix in = random_matrix(rng, 6, 5), r = random_matrix(rng, 6, 5), out;
  auto loss = [&] {
    relu_forward(out, in);
    return project(out, r);
  };
  auto sig = [&] {
    Signature s;
    for (Eigen::Index i = 0; i < out.size(); ++i) s.push_back(out.data()[i] > 0);
    return s;
  };
  loss();
  Matrix grad = r;
  relu_backward(grad, out);
  GradCheckOptions opt;
  auto res = check_gradient(in.data(), grad.data(), in.size(), loss, sig, rng, opt, "input");
  EXPECT_TRUE(res.ok(opt)) << res.report;
}

TEST(Layers, TanhBackwardMatchesFiniteDifferences) {
  Rng rng(5);
  Matrix in = random_matrix(rng, 6, 5), r = random_matrix(rng, 6, 5), out;
  auto loss = [&] {
    tanh_forward(out, in);
    return project(out, r);
  };
  loss();
  Matrix grad = r;
  tanh_backward(grad, out);
  GradCheckOptions opt;
  auto res = check_gradient(in.data(), grad.data(), in.size(), loss, nullptr, rng, opt, "input");
  EXPECT_TRUE(res.ok(opt)) << res.report;
}

TEST(Layers, LayerNormBackwardMatchesFiniteDifferences) {
  Rng rng(6);
  ParamLayout layout;
  const int g = layout.add("gamma", 8, 1), b = layout.add("beta", 8, 1);
  Parameters params(layout);
  rng.fill_normal(params.value(g));
  rng.fill_normal(params.value(b));
  Matrix in = random_matrix(rng, 8, 5, 2.0f), r = random_matrix(rng, 8, 5), out, din;
  RowVector mean, rstd;
  auto loss = [&] {
    layernorm_forward(out, mean, rstd, in, params.value(g), params.value(b));
    return project(out, r);
  };
  loss();
  params.zero_grad();
  layernorm_backward(din, params.grad(g), params.grad(b), r, in, mean, rstd, params.value(g));
  GradCheckOptions opt;
  auto res_p = check_gradient(params.values().data(), params.grads().data(), params.values().size(), loss, nullptr,
                              rng, opt, "params");
  EXPECT_TRUE(res_p.ok(opt)) << res_p.report;
  auto res_x = check_gradient(in.data(), din.data(), in.size(), loss, nullptr, rng, opt, "input");
  EXPECT_TRUE(res_x.ok(opt)) << res_x.report;
  // Normalized columns: zero mean, unit variance before the affine part.
  EXPECT_NEAR(((in.col(0).array() - mean(0)) * rstd(0)).square().mean(), 1.0, 1e-3);
}

TEST(Losses, MseMatchesDefinitionAndGradient) {
  Rng rng(7);
  Matrix pred = random_matrix(rng, 3, 4), target = random_matrix(rng, 3, 4), dpred;
  const double expected = (pred - target).cast<double>().array().square().mean();
  EXPECT_NEAR(mse_loss(pred, target), expected, 1e-6);
  mse_loss_backward(dpred, pred, target, 1.0f);
  GradCheckOptions opt;
  auto res = check_gradient(pred.data(), dpred.data(), pred.size(), [&] { return mse_loss(pred, target); }, nullptr,
                            rng, opt, "pred");
  EXPECT_TRUE(res.ok(opt)) << res.report;
}

TEST(Losses, GaussianLogProbMatchesClosedFormAndGradient) {
  Rng rng(8);
  Matrix y = random_matrix(rng, 3, 6), mean = random_matrix(rng, 3, 6), log_std = random_matrix(rng, 3, 6, 0.5f);
  RowVector logp, w(6), dlogp;
  rng.fill_normal(w);
  gaussian_log_prob(logp, y, mean, log_std);
  double by_hand = 0;
  for (int r = 0; r < 3; ++r) {
    const double sigma = std::exp(static_cast<double>(log_std(r, 0)));
    const double z = (y(r, 0) - mean(r, 0)) / sigma;
    by_hand += -0.5 * z * z - std::log(sigma) - 0.5 * std::log(2 * M_PI);
  }
  EXPECT_NEAR(logp(0), by_hand, 1e-5);
  auto loss = [&] {
    gaussian_log_prob(logp, y, mean, log_std);
    return project(logp, w);
  };
  Matrix dmean, dlog_std;
  gaussian_log_prob_backward(dmean, dlog_std, w, y, mean, log_std);
  GradCheckOptions opt;
  auto res_m = check_gradient(mean.data(), dmean.data(), mean.size(), loss, nullptr, rng, opt, "mean");
  EXPECT_TRUE(res_m.ok(opt)) << res_m.report;
  auto res_s = check_gradient(log_std.data(), dlog_std.data(), log_std.size(), loss, nullptr, rng, opt, "log_std");
  EXPECT_TRUE(res_s.ok(opt)) << res_s.report;
}

TEST(GradCheck, DetectsAWrongGradient) {
  // The checker itself must be able to fail: a 10% error in one coordinate is caught.
  Rng rng(9);
  LinearFixture f(rng, 4, 3, 5);
  auto loss = [&] {
    linear_forward(f.out, f.params.value(f.w), f.params.value(f.b), f.in);
    return project(f.out, f.r);
  };
  loss();
  f.params.zero_grad();
  linear_backward_params(f.params.grad(f.w), f.params.grad(f.b), f.r, f.in);
  f.params.grads()(2) *= 1.1f;
  GradCheckOptions opt;
  opt.max_coords = 1000;
  auto res = check_gradient(f.params.values().data(), f.params.grads().data(), f.params.values().size(), loss,
                            nullptr, rng, opt, "params");
  EXPECT_FALSE(res.ok(opt));
  EXPECT_EQ(res.failed, 1);
}

}  // namespace
}  // namespace hipode::nn
