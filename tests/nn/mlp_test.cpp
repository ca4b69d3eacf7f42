#include "nn/mlp.hpp"

#include <gtest/gtest.h>

#include "grad_check.hpp"

namespace hipode::nn {
namespace {

using testing::check_gradient;
using testing::GradCheckOptions;
using testing::project;
using testing::Signature;

Signature relu_masks(const MlpWorkspace& ws) {
  Signature s;
  for (std::size_t l = 0; l + 1 < ws.out.size(); ++l)
    for (Eigen::Index i = 0; i < ws.out[l].size(); ++i) s.push_back(ws.out[l].data()[i] > 0);
  // LayerNorm nets: the kink is on the LN output; out[] after ReLU already encodes it.
  return s;
}

struct MlpCase {
  const char* name;
  MlpSpec spec;
};
void PrintTo(const MlpCase& c, std::ostream* os) { *os << c.name; }

class MlpGradient : public ::testing::TestWithParam<MlpCase> {};

TEST_P(MlpGradient, BackwardMatchesFiniteDifferences) {
  const MlpSpec spec = GetParam().spec;
  Rng rng(11);
  ParamLayout layout;
  Mlp mlp(spec, layout, "net.");
  Parameters params(layout);
  mlp.init(params, rng);
  MlpWorkspace ws;
  const int batch = 6;
  Matrix x(spec.input_dim, batch), r(spec.output_dim, batch), dx;
  rng.fill_normal(x);
  rng.fill_normal(r);
  auto loss = [&] { return project(mlp.forward(params, ws, x), r); };
  loss();
  params.zero_grad();
  mlp.backward(params, ws, r, &dx);
  GradCheckOptions opt;
  opt.max_coords = 60;
  auto sig = [&] { return relu_masks(ws); };
  auto res_p = check_gradient(params.values().data(), params.grads().data(), params.values().size(), loss, sig, rng,
                              opt, "params");
  EXPECT_TRUE(res_p.ok(opt)) << res_p.report << " checked " << res_p.checked << " skipped " << res_p.skipped;
  auto res_x = check_gradient(x.data(), dx.data(), x.size(), loss, sig, rng, opt, "input");
  EXPECT_TRUE(res_x.ok(opt)) << res_x.report << " checked " << res_x.checked << " skipped " << res_x.skipped;

  // kInputOnly gives the same input gradient and leaves parameter grads untouched.
  const Vector grads_before = params.grads();
  Matrix dx_only;
  loss();
  mlp.backward(params, ws, r, &dx_only, Mlp::Grads::kInputOnly);
  EXPECT_TRUE(dx_only.isApprox(dx));
  EXPECT_EQ(params.grads(), grads_before);
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, MlpGradient,
    ::testing::Values(MlpCase{"relu", {5, {8, 8}, 3, Activation::kReLU, false, Activation::kNone}},
                      MlpCase{"relu_tanh_out", {4, {7, 6}, 2, Activation::kReLU, false, Activation::kTanh}},
                      MlpCase{"tanh_hidden", {3, {5}, 4, Activation::kTanh, false, Activation::kNone}},
                      MlpCase{"layernorm", {5, {8, 8}, 3, Activation::kReLU, true, Activation::kNone}},
                      // widths >= 16 take the gemm kernel path
                      MlpCase{"wide_kernel_path", {17, {48, 32}, 20, Activation::kReLU, false, Activation::kTanh}}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(Mlp, DefaultInitUsesPytorchBounds) {
  Rng rng(3);
  ParamLayout layout;
  Mlp mlp({16, {64}, 2}, layout, "");
  Parameters params(layout);
  mlp.init(params, rng);
  const float bound0 = 1.0f / 4.0f, bound1 = 1.0f / 8.0f;
  const auto w0 = params.value(layout.find("l0.weight"));
  const auto w1 = params.value(layout.find("l1.weight"));
  EXPECT_LE(w0.cwiseAbs().maxCoeff(), bound0);
  EXPECT_GT(w0.cwiseAbs().maxCoeff(), 0.95f * bound0);
  EXPECT_LE(w1.cwiseAbs().maxCoeff(), bound1);
  EXPECT_LE(params.value(layout.find("l1.bias")).cwiseAbs().maxCoeff(), bound1);
  // Same seed, same weights.
  Parameters again(layout);
  Rng rng2(3);
  mlp.init(again, rng2);
  EXPECT_EQ(again.values(), params.values());
}

TEST(Mlp, SeveralNetsShareOneFlatBuffer) {
  ParamLayout layout;
  Mlp a({3, {4}, 1}, layout, "q1.");
  Mlp b({3, {4}, 1}, layout, "q2.");
  EXPECT_EQ(layout.views().size(), 8u);
  EXPECT_GE(layout.find("q2.l1.bias"), 0);
  Parameters target(layout, false), online(layout);
  online.values().setOnes();
  soft_update(target, online, 0.25f);
  EXPECT_FLOAT_EQ(target.values()(0), 0.25f);
  soft_update(target, online, 0.25f);
  EXPECT_FLOAT_EQ(target.values()(0), 0.4375f);
}

}  // namespace
}  // namespace hipode::nn
