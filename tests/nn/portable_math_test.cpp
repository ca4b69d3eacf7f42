// nn/portable_math.hpp: each function gives the bits of the order it defines (a scalar loop of
// that order here), and an element's exp / tanh / log1p does not depend on where it sits or how
// long its array is. Together with gemm_test.cpp's check of the kernels, this is why an
// x86-64-v3 and an x86-64-v4 build train the same networks (learners_test.cpp holds the bits).
#include "nn/portable_math.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "nn/rng.hpp"

namespace hipode::nn {
namespace {

// Values over many magnitudes and both signs, so that any other summation order rounds differently.
std::vector<float> spread_values(long n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<float> x(n);
  for (long i = 0; i < n; ++i) x[i] = rng.normal() * std::exp2(static_cast<float>(rng.below(24)) - 12.0f);
  return x;
}

template <class Acc, class Add>
Acc defined_order(const std::vector<float>& x, Add add) {
  Acc partial[8] = {};
  for (std::size_t i = 0; i < x.size(); ++i) partial[i % 8] = add(partial[i % 8], x[i]);
  return ((partial[0] + partial[1]) + (partial[2] + partial[3])) +
         ((partial[4] + partial[5]) + (partial[6] + partial[7]));
}

template <class T>
bool same_bits(T a, T b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

TEST(PortableSum, GivesTheBitsOfItsDefinedOrderForEveryLength) {
  for (long n : {0L, 1L, 7L, 8L, 9L, 15L, 16L, 17L, 255L, 256L, 1000L, 4099L}) {
    const std::vector<float> x = spread_values(n, 100 + n);
    const float expected = defined_order<float>(x, [](float a, float v) { return a + v; });
    EXPECT_TRUE(same_bits(sum(x.data(), n), expected)) << "n " << n << ": " << sum(x.data(), n) << " vs " << expected;
    const double in_double = defined_order<double>(x, [](double a, float v) { return a + static_cast<double>(v); });
    EXPECT_TRUE(same_bits(sum_in_double(x.data(), n), in_double)) << "n " << n;
    const double squares = defined_order<double>(
        x, [](double a, float v) { return std::fma(static_cast<double>(v), static_cast<double>(v), a); });
    EXPECT_TRUE(same_bits(sum_of_squares_in_double(x.data(), n), squares)) << "n " << n;
    // And it is a sum: close to the exact one.
    long double exact = 0;
    for (float v : x) exact += v;
    EXPECT_NEAR(sum_in_double(x.data(), n), static_cast<double>(exact),
                1e-9 * (1 + std::fabs(static_cast<double>(exact))));
  }
}

TEST(PortableSum, OfAnExpressionEqualsTheSumOfItsEvaluatedValues) {
  Rng rng(3);
  Matrix a(5, 37), b(5, 37);
  rng.fill_normal(a);
  rng.fill_normal(b);
  const Matrix product = a.cwiseProduct(b);
  EXPECT_TRUE(same_bits(sum(a.cwiseProduct(b)), sum(product.data(), product.size())));
  EXPECT_TRUE(same_bits(mean_in_double(a.array() * b.array()),
                        sum_in_double(product.data(), product.size()) / static_cast<double>(product.size())));
}

TEST(PortableRowSums, AddEachRowInColumnOrder) {
  Rng rng(4);
  for (auto [rows, cols] : {std::pair{1L, 256L}, {3L, 256L}, {11L, 37L}, {256L, 256L}, {17L, 1L}}) {
    Matrix x(rows, cols), out(rows, 1);
    rng.fill_normal(x);
    rng.fill_normal(out);
    Matrix expected = out;
    for (long i = 0; i < rows; ++i) {
      float s = 0;
      for (long j = 0; j < cols; ++j) s += x(i, j);
      expected(i, 0) = expected(i, 0) + s;
    }
    add_row_sums(out, x);
    EXPECT_EQ(std::memcmp(out.data(), expected.data(), sizeof(float) * rows), 0) << rows << " x " << cols;
    RowVector columns;
    column_sums(columns, x);
    for (long j = 0; j < cols; ++j) {
      const std::vector<float> column(x.col(j).data(), x.col(j).data() + rows);
      EXPECT_TRUE(same_bits(columns(j), defined_order<float>(column, [](float a, float v) { return a + v; })));
    }
  }
}

// An element's result is the same in a full packet, in a padded tail, alone, and inside a block
// of a larger matrix (outer stride != rows): what makes it independent of the vector width.
template <class Fn>
void expect_position_independent(Fn fn, const Matrix& x, const char* name) {
  Matrix whole = x;
  fn(MatrixRef(whole));
  for (long j = 0; j < x.cols(); ++j)
    for (long i = 0; i < x.rows(); ++i) {
      Matrix one = x.block(i, j, 1, 1);
      fn(MatrixRef(one));
      ASSERT_TRUE(same_bits(one(0, 0), whole(i, j))) << name << " at (" << i << ", " << j << ")";
    }
  Matrix strided = x;
  fn(MatrixRef(strided.topRows(x.rows() - 1)));
  for (long j = 0; j < x.cols(); ++j)
    for (long i = 0; i + 1 < x.rows(); ++i)
      ASSERT_TRUE(same_bits(strided(i, j), whole(i, j))) << name << " in a block, at (" << i << ", " << j << ")";
  for (long j = 0; j < x.cols(); ++j)
    ASSERT_TRUE(same_bits(strided(x.rows() - 1, j), x(x.rows() - 1, j))) << name << ": wrote outside its block";
}

TEST(PortableElementwise, AnElementsValueDoesNotDependOnWhereItSits) {
  Rng rng(5);
  Matrix x(13, 7);  // 91 elements: packets and a tail, in columns that do not fill packets
  rng.fill_normal(x);
  x *= 4.0f;
  expect_position_independent([](MatrixRef m) { exp_in_place(m); }, x, "exp");
  expect_position_independent([](MatrixRef m) { tanh_in_place(m); }, x, "tanh");
  const Matrix positive = x.cwiseAbs();
  expect_position_independent([](MatrixRef m) { log1p_in_place(m); }, positive, "log1p");
  expect_position_independent([](MatrixRef m) { sqrt_in_place(m); }, positive, "sqrt");
}

TEST(PortableElementwise, SqrtIsCorrectlyRounded) {
  Matrix x(1, 1001);
  for (long i = 0; i < x.cols(); ++i) x(0, i) = std::ldexp(1.0f + 0.001f * static_cast<float>(i), static_cast<int>(i % 41) - 20);
  Matrix y = x;
  sqrt_in_place(y);
  for (long i = 0; i < x.cols(); ++i) ASSERT_TRUE(same_bits(y(0, i), std::sqrt(x(0, i)))) << x(0, i);
}

TEST(PortableElementwise, AreCloseToLibm) {
  Matrix x(1, 2001);
  for (long i = 0; i < x.cols(); ++i) x(0, i) = -20.0f + 0.02f * static_cast<float>(i);
  const Matrix e = nn::exp(x), t = nn::tanh(x), sp = softplus(x), sg = sigmoid(x);
  for (long i = 0; i < x.cols(); ++i) {
    const double v = x(0, i);
    EXPECT_NEAR(e(0, i), std::exp(v), 2e-6 * std::exp(v)) << v;
    EXPECT_NEAR(t(0, i), std::tanh(v), 2e-6) << v;
    EXPECT_NEAR(sp(0, i), std::log1p(std::exp(v)), 2e-6 * (1 + std::log1p(std::exp(v)))) << v;
    EXPECT_NEAR(sg(0, i), 1 / (1 + std::exp(-v)), 2e-6) << v;
  }
}

}  // namespace
}  // namespace hipode::nn
