#include "nn/gemm.hpp"

#include <gtest/gtest.h>

#include "nn/rng.hpp"
#include "nn/tensor.hpp"

namespace hipode::nn {
namespace {

struct Shape {
  long m, n, k;
};

void PrintTo(const Shape& s, std::ostream* os) { *os << "m " << s.m << ", n " << s.n << ", k " << s.k; }

class Gemm : public ::testing::TestWithParam<Shape> {};

TEST_P(Gemm, MatchesEigenForEveryEpilogueAndLayout) {
  const auto [m, n, k] = GetParam();
  if (!gemm_kernel_available(m)) GTEST_SKIP() << "kernel not built for this CPU / shape";
  Rng rng(static_cast<std::uint64_t>(m * 1000 + n * 10 + k));
  Matrix a(m, k), b(k, n), bt(n, k), c0(m, n);
  Vector bias(m);
  rng.fill_normal(a);
  rng.fill_normal(b);
  bt = b.transpose();
  rng.fill_normal(c0);
  rng.fill_normal(bias);
  const Matrix ref = a * b;
  const float tol = 1e-4f * static_cast<float>(k);
  for (bool transposed : {false, true}) {
    const float* bp = transposed ? bt.data() : b.data();
    const long b_k = transposed ? n : 1, b_j = transposed ? 1 : k;
    Matrix c = c0;
    gemm(m, n, k, a.data(), m, bp, b_k, b_j, c.data(), m, GemmEpilogue::kStore);
    EXPECT_LT((c - ref).cwiseAbs().maxCoeff(), tol);
    c = c0;
    gemm(m, n, k, a.data(), m, bp, b_k, b_j, c.data(), m, GemmEpilogue::kAccumulate);
    EXPECT_LT((c - (c0 + ref)).cwiseAbs().maxCoeff(), tol);
    gemm(m, n, k, a.data(), m, bp, b_k, b_j, c.data(), m, GemmEpilogue::kBias, bias.data());
    EXPECT_LT((c - (ref.colwise() + bias)).cwiseAbs().maxCoeff(), tol);
    gemm(m, n, k, a.data(), m, bp, b_k, b_j, c.data(), m, GemmEpilogue::kBiasRelu, bias.data());
    EXPECT_LT((c - (ref.colwise() + bias).cwiseMax(0.0f)).cwiseAbs().maxCoeff(), tol);
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, Gemm,
                         ::testing::Values(Shape{256, 256, 256}, Shape{256, 256, 14}, Shape{256, 14, 256},
                                           Shape{750, 256, 9}, Shape{33, 7, 5}, Shape{16, 1, 1}, Shape{47, 25, 3},
                                           Shape{64, 13, 300}, Shape{40, 30, 1000}));

TEST(Transpose, MatchesEigenIncludingRaggedEdges) {
  Rng rng(5);
  for (auto [rows, cols] : {std::pair{16L, 16L}, {256L, 256L}, {750L, 750L}, {33L, 17L}, {5L, 40L}, {40L, 3L}}) {
    Matrix src(rows, cols), dst(cols, rows);
    rng.fill_normal(src);
    dst.setConstant(42.0f);
    transpose(rows, cols, src.data(), rows, dst.data(), cols);
    EXPECT_EQ(dst, src.transpose()) << rows << "x" << cols;
  }
}

}  // namespace
}  // namespace hipode::nn
