#include "nn/gemm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "nn/rng.hpp"
#include "nn/tensor.hpp"

namespace hipode::nn {
namespace {

struct Shape {
  long m, n, k;
};

void PrintTo(const Shape& s, std::ostream* os) { *os << "m " << s.m << ", n " << s.n << ", k " << s.k; }

class Gemm : public ::testing::TestWithParam<Shape> {};

// Random operands of one shape: A, B and B^T (both layouts the kernels take), C's old value, a bias.
struct Operands {
  Matrix a, b, bt, c0;
  Vector bias;
  Operands(long m, long n, long k, std::uint64_t seed) : a(m, k), b(k, n), c0(m, n), bias(m) {
    Rng rng(seed);
    rng.fill_normal(a);
    rng.fill_normal(b);
    bt = b.transpose();
    rng.fill_normal(c0);
    rng.fill_normal(bias);
  }
};

TEST_P(Gemm, MatchesEigenForEveryEpilogueAndLayout) {
  const auto [m, n, k] = GetParam();
  if (!gemm_kernel_available(m)) GTEST_SKIP() << "kernel not built for this CPU / shape";
  const auto [a, b, bt, c0, bias] = Operands(m, n, k, static_cast<std::uint64_t>(m * 1000 + n * 10 + k));
  const Matrix ref = a * b;
  const float tol = 1e-4f * static_cast<float>(std::max(k, 1L));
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

// The arithmetic gemm.cpp defines, one scalar fused multiply-add at a time: every kernel (AVX2's
// 16x6 tile, AVX-512's 32x12) must give exactly these bits, so builds of either width train the
// same networks from the same seed.
Matrix defined_arithmetic(long m, long n, long k, const Matrix& a, const Matrix& b, const Matrix& c_old,
                          GemmEpilogue epilogue, const Vector& bias) {
  Matrix c(m, n);
  for (long j = 0; j < n; ++j)
    for (long i = 0; i < m; ++i) {
      float stored = c_old(i, j);
      for (long k0 = 0; k0 == 0 || k0 < k; k0 += kGemmDepthBlock) {
        float acc = 0.0f;
        for (long kk = k0; kk < std::min(k, k0 + kGemmDepthBlock); ++kk) acc = std::fma(a(i, kk), b(kk, j), acc);
        stored = (k0 == 0 && epilogue != GemmEpilogue::kAccumulate) ? acc : acc + stored;
      }
      if (epilogue == GemmEpilogue::kBias || epilogue == GemmEpilogue::kBiasRelu) stored = stored + bias(i);
      if (epilogue == GemmEpilogue::kBiasRelu) stored = stored > 0.0f ? stored : 0.0f;
      c(i, j) = stored;
    }
  return c;
}

bool same_bits(const Matrix& x, const Matrix& y) {
  return x.size() == y.size() && std::memcmp(x.data(), y.data(), sizeof(float) * x.size()) == 0;
}

TEST_P(Gemm, GivesTheBitsOfItsDefinedArithmeticOnEveryVectorWidth) {
  const auto [m, n, k] = GetParam();
  if (!gemm_kernel_available(m)) GTEST_SKIP() << "kernel not built for this CPU / shape";
  const auto [a, b, bt, c0, bias] = Operands(m, n, k, static_cast<std::uint64_t>(m * 7919 + n * 31 + k));
  for (GemmEpilogue e : {GemmEpilogue::kStore, GemmEpilogue::kAccumulate, GemmEpilogue::kBias,
                         GemmEpilogue::kBiasRelu}) {
    const Matrix expected = defined_arithmetic(m, n, k, a, b, c0, e, bias);
    for (GemmKernel kernel : gemm_kernels_built())
      for (bool transposed : {false, true}) {
        Matrix c = c0;
        gemm_with(kernel, m, n, k, a.data(), m, transposed ? bt.data() : b.data(), transposed ? n : 1,
                  transposed ? 1 : k, c.data(), m, e, bias.data());
        EXPECT_TRUE(same_bits(c, expected))
            << (kernel == GemmKernel::kAvx512 ? "AVX-512" : "AVX2") << " tile, epilogue " << static_cast<int>(e)
            << (transposed ? ", B^T" : "") << ": largest difference " << (c - expected).cwiseAbs().maxCoeff();
      }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, Gemm,
                         ::testing::Values(Shape{256, 256, 256}, Shape{256, 256, 14}, Shape{256, 14, 256},
                                           Shape{750, 256, 9}, Shape{33, 7, 5}, Shape{16, 1, 1}, Shape{47, 25, 3},
                                           Shape{64, 13, 300}, Shape{40, 30, 1000}, Shape{1, 256, 256},
                                           Shape{3, 256, 256}, Shape{11, 256, 7}, Shape{256, 256, 513},
                                           Shape{5, 3, 0}));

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
