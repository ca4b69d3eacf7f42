#include "stats/statistics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace hipode::stats {
namespace {

using Sample = std::vector<double>;
using Tasks = std::vector<std::vector<double>>;
constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Expects std::invalid_argument whose message names the function and contains `detail`.
template <class Call>
void expect_invalid(Call call, const std::string& function, const std::string& detail) {
  try {
    call();
    ADD_FAILURE() << "stats::" << function << " did not throw (expected: " << detail << ")";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("stats::" + function + ": "), std::string::npos) << message;
    EXPECT_NE(message.find(detail), std::string::npos) << message;
  }
}

// Student t density, integrated by Simpson's rule below: an estimate independent of the
// incomplete beta function.
double student_t_density(double t, double dof) {
  return std::exp(std::lgamma((dof + 1) / 2) - std::lgamma(dof / 2)) / std::sqrt(dof * M_PI) *
         std::pow(1 + t * t / dof, -(dof + 1) / 2);
}

double integrate_density(double from, double to, double dof) {
  const int intervals = 2000;  // even; error ~ h^4, far below the tolerances used
  const double h = (to - from) / intervals;
  double sum = student_t_density(from, dof) + student_t_density(to, dof);
  for (int i = 1; i < intervals; ++i) sum += (i % 2 ? 4 : 2) * student_t_density(from + i * h, dof);
  return sum * h / 3;
}

// ---------------------------------------------------------------------------------------------
// Summaries

TEST(StatsSummary, MeanAndSampleStd) {
  // x = {2,4,4,4,5,5,7,9}: mean 40 / 8 = 5; squared deviations 9+1+1+1+0+0+4+16 = 32;
  // sample variance 32 / 7, std sqrt(32 / 7) = 2.1380899352993950.
  const Sample x = {2, 4, 4, 4, 5, 5, 7, 9};
  EXPECT_DOUBLE_EQ(mean(x), 5.0);
  EXPECT_NEAR(sample_std(x), 2.1380899352993950, 1e-15);
  EXPECT_EQ(sample_std(Sample{3.5}), 0.0);            // a single value has no spread
  EXPECT_EQ(sample_std(Sample{0.1, 0.1, 0.1}), 0.0);  // exactly 0, though the rounded mean is not 0.1
}

TEST(StatsSummary, QuantileInterpolatesLinearlyLikeNumpy) {
  // Sorted {1,2,3,4}; position q (n - 1) = 3q: q = 0.1 -> 0.3 -> 1 + 0.3 (2 - 1) = 1.3;
  // q = 0.5 -> 1.5 -> 2.5; q = 0.9 -> 2.7 -> 3.7; q = 0 and 1 are the extremes (np.quantile agrees).
  const Sample x = {4, 1, 3, 2};
  EXPECT_DOUBLE_EQ(quantile(x, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(quantile(x, 0.1), 1.3);
  EXPECT_DOUBLE_EQ(quantile(x, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(quantile(x, 0.9), 3.7);
  EXPECT_DOUBLE_EQ(quantile(x, 1.0), 4.0);
  // {10, 20, 40}: q = 0.75 -> position 1.5 -> 20 + 0.5 (40 - 20) = 30.
  EXPECT_DOUBLE_EQ(quantile(Sample{40, 10, 20}, 0.75), 30.0);
  EXPECT_DOUBLE_EQ(quantile(Sample{7}, 0.3), 7.0);
  EXPECT_DOUBLE_EQ(median(Sample{5, 1, 3}), 3.0);
  EXPECT_DOUBLE_EQ(median(Sample{5, 1, 3, 10}), 4.0);  // (3 + 5) / 2
}

TEST(StatsSummary, IqmTrimsFloorQuarterEachSide) {
  // 1..8: floor(8 / 4) = 2 dropped each side -> mean(3, 4, 5, 6) = 4.5.
  EXPECT_DOUBLE_EQ(iqm(Sample{8, 1, 7, 2, 6, 3, 5, 4}), 4.5);
  // 10 values, floor(2.5) = 2: sorted -50,1 | 2,3,4,5,6,8 | 10,100 -> 28 / 6.
  EXPECT_DOUBLE_EQ(iqm(Sample{10, 1, 8, 3, 100, 2, 5, -50, 4, 6}), 28.0 / 6.0);
  // 5 values, floor(1.25) = 1: {1,2,3,4,100} -> mean(2, 3, 4) = 3 (the outlier is gone).
  EXPECT_DOUBLE_EQ(iqm(Sample{100, 4, 3, 2, 1}), 3.0);
  // 3 values, floor(0.75) = 0: nothing trimmed, the plain mean.
  EXPECT_DOUBLE_EQ(iqm(Sample{1, 2, 9}), 4.0);
}

TEST(StatsSummary, InvalidInputsThrowNamingTheFunction) {
  expect_invalid([] { mean(Sample{}); }, "mean", "x has 0 values");
  expect_invalid([] { sample_std(Sample{}); }, "sample_std", "x has 0 values");
  expect_invalid([] { median(Sample{}); }, "median", "x has 0 values");
  expect_invalid([] { iqm(Sample{}); }, "iqm", "x has 0 values");
  expect_invalid([] { quantile(Sample{1, 2}, 1.5); }, "quantile", "not in [0, 1]");
  expect_invalid([] { quantile(Sample{1, std::nan("")}, 0.5); }, "quantile", "x[1] is not finite");
  expect_invalid([] { mean(Sample{1, kInfinity}); }, "mean", "x[1] is not finite");
}

// ---------------------------------------------------------------------------------------------
// Student t distribution

TEST(StatsStudentT, CdfAtKnownValues) {
  for (double dof : {0.5, 1.0, 4.0, 30.0, kInfinity}) EXPECT_DOUBLE_EQ(student_t_cdf(0, dof), 0.5) << dof;
  // dof 1 is Cauchy: F(t) = 1/2 + atan(t) / pi, so F(1) = 0.75.
  EXPECT_NEAR(student_t_cdf(1, 1), 0.75, 1e-14);
  EXPECT_NEAR(student_t_cdf(-1, 1), 0.25, 1e-14);
  // dof 2: F(t) = 1/2 + t / (2 sqrt(2 + t^2)); F(1) = 1/2 + 1 / (2 sqrt 3) = 0.78867513459481287.
  EXPECT_NEAR(student_t_cdf(1, 2), 0.78867513459481287, 1e-14);
  // dof 4: F(t) = 1/2 + (3/8) u (1 - t^2 / (12 s)), s = 1 + t^2 / 4, u = t / sqrt(s). The table's
  // 97.5% point is 2.776; F(2.776) = 0.97498861084001 by the formula.
  EXPECT_NEAR(student_t_cdf(2.776, 4), 0.975, 1e-4);
  EXPECT_NEAR(student_t_cdf(2.776, 4), 0.97498861084001, 1e-13);
  // Infinite dof is the normal: Phi(1.959963984540054) = 0.975.
  EXPECT_NEAR(student_t_cdf(1.959963984540054, kInfinity), 0.975, 1e-15);
  EXPECT_EQ(student_t_cdf(kInfinity, 3), 1.0);
  EXPECT_EQ(student_t_cdf(-kInfinity, 3), 0.0);
}

TEST(StatsStudentT, CdfMatchesIntegratedDensityAtFractionalDof) {
  // Welch's dof is fractional; 1/2 + integral of the density over [0, t] (Simpson) = 0.9127597147067681.
  EXPECT_NEAR(student_t_cdf(1.5, 7.5), 0.9127597147067681, 1e-12);
  for (double dof : {0.7, 3.2347, 12.5})
    for (double t : {0.3, 1.0, 2.5, 6.0})
      EXPECT_NEAR(student_t_cdf(t, dof), 0.5 + integrate_density(0, t, dof), 1e-9) << "dof " << dof << " t " << t;
}

TEST(StatsStudentT, QuantileMatchesTablesAndClosedForms) {
  // dof 4, 97.5%: table 2.7764 (2.7764451051977987 to 16 digits).
  EXPECT_NEAR(student_t_quantile(0.975, 4), 2.7764, 1e-4);
  EXPECT_NEAR(student_t_quantile(0.975, 4), 2.7764451051977987, 1e-12);
  // dof 1: tan(pi (p - 1/2)) = tan(0.475 pi) = 12.706204736174696 (table 12.706).
  EXPECT_NEAR(student_t_quantile(0.975, 1), 12.706204736174696, 1e-10);
  // dof 2: (2p - 1) / sqrt(2 p (1 - p)) = 0.95 / sqrt(0.04875) = 4.302652729749462 (table 4.303).
  EXPECT_NEAR(student_t_quantile(0.975, 2), 4.302652729749462, 1e-12);
  // dof 30, 97.5%: table 2.042; dof 4, 99.5%: table 4.604.
  EXPECT_NEAR(student_t_quantile(0.975, 30), 2.0423, 1e-4);
  EXPECT_NEAR(student_t_quantile(0.995, 4), 4.6041, 1e-4);
  // Symmetric up to the rounding of 1 - 0.975 = 0.025000000000000022.
  EXPECT_NEAR(student_t_quantile(0.025, 4), -student_t_quantile(0.975, 4), 1e-13);
  EXPECT_EQ(student_t_quantile(0.5, 4), 0.0);
  EXPECT_EQ(student_t_quantile(0, 4), -kInfinity);
  EXPECT_EQ(student_t_quantile(1, 4), kInfinity);
}

TEST(StatsStudentT, QuantileInvertsCdfIntoTheTails) {
  for (double dof : {0.5, 1.0, 3.2, 10.0, 100.0})
    for (double p : {1e-10, 0.01, 0.3, 0.7, 0.999}) {
      const double t = student_t_quantile(p, dof);
      EXPECT_NEAR(student_t_cdf(t, dof), p, 1e-12 * std::max(p, 1e-3)) << "dof " << dof << " p " << p;
    }
}

TEST(StatsStudentT, InvalidArgumentsThrow) {
  expect_invalid([] { student_t_cdf(1, 0); }, "student_t_cdf", "dof");
  expect_invalid([] { student_t_cdf(std::nan(""), 3); }, "student_t_cdf", "NaN");
  expect_invalid([] { student_t_quantile(1.5, 3); }, "student_t_quantile", "p ");
  expect_invalid([] { student_t_quantile(0.5, -1); }, "student_t_quantile", "dof");
}

// ---------------------------------------------------------------------------------------------
// Paired and Welch t tests

TEST(StatsPairedTTest, FivePairsWorkedByHand) {
  // differences {1,2,3,4,5}: mean 3; squared deviations 4+1+0+1+4 = 10, variance 10/4, sd 1.5811388300841898;
  // standard error sd / sqrt 5 = sqrt(1/2); t = 3 sqrt 2 = 4.242640687119285, dof 4.
  // Two-sided p = 2 (1 - F4(t)) with the dof-4 formula above: s = 5.5, u = 1.8090680674665816,
  // F4 = 0.9933822002181587, p = 0.0132355995636826 (tables: between 0.01 and 0.02).
  // 95% interval 3 -+ 2.7764451051977987 sqrt(1/2) = [1.0367568385224, 4.9632431614776].
  const Sample treatment = {3, 5, 4, 6, 7}, control = {2, 3, 1, 2, 2};
  const PairedTest test = paired_t_test(treatment, control);
  EXPECT_EQ(test.n, 5u);
  EXPECT_DOUBLE_EQ(test.mean_difference, 3.0);
  EXPECT_NEAR(test.std_difference, 1.5811388300841898, 1e-15);
  EXPECT_NEAR(test.t, 4.242640687119285, 1e-13);
  EXPECT_EQ(test.dof, 4.0);
  EXPECT_NEAR(test.p_value, 0.0132355995636826, 1e-12);
  EXPECT_NEAR(test.ci_low, 1.0367568385224, 1e-11);
  EXPECT_NEAR(test.ci_high, 4.9632431614776, 1e-11);
  // p = 0.013 > 0.01, so the 99% interval must reach past 0: 3 - 4.604094871349998 sqrt(1/2) = -0.2556
  // (the 99.5% point of dof 4, solved from the dof-4 formula; table 4.604).
  const PairedTest wide = paired_t_test(treatment, control, 0.99);
  EXPECT_NEAR(wide.ci_low, 3 - 4.604094871349998 * std::sqrt(0.5), 1e-11);
  EXPECT_LT(wide.ci_low, 0.0);
  // Swapping the conditions mirrors everything but p.
  const PairedTest swapped = paired_t_test(control, treatment);
  EXPECT_DOUBLE_EQ(swapped.t, -test.t);
  EXPECT_DOUBLE_EQ(swapped.p_value, test.p_value);
  EXPECT_DOUBLE_EQ(swapped.ci_high, -test.ci_low);
}

TEST(StatsPairedTTest, EqualDifferencesDecideBySignAlone) {
  // Every difference 2: no spread, p = 0, t = +inf, the interval is the point 2.
  const PairedTest shifted = paired_t_test(Sample{3, 4, 5}, Sample{1, 2, 3});
  EXPECT_EQ(shifted.mean_difference, 2.0);
  EXPECT_EQ(shifted.std_difference, 0.0);
  EXPECT_EQ(shifted.t, kInfinity);
  EXPECT_EQ(shifted.p_value, 0.0);
  EXPECT_EQ(shifted.ci_low, 2.0);
  EXPECT_EQ(shifted.ci_high, 2.0);
  // Identical conditions: p = 1, t = 0.
  const PairedTest same = paired_t_test(Sample{0.1, 0.7}, Sample{0.1, 0.7});
  EXPECT_EQ(same.t, 0.0);
  EXPECT_EQ(same.p_value, 1.0);
  EXPECT_EQ(same.ci_low, 0.0);
  EXPECT_EQ(same.ci_high, 0.0);
}

TEST(StatsPairedTTest, InvalidInputsThrow) {
  expect_invalid([] { paired_t_test(Sample{1, 2, 3, 4, 5}, Sample{1, 2, 3, 4}); }, "paired_t_test",
                 "treatment has 5 values and control 4");
  expect_invalid([] { paired_t_test(Sample{1}, Sample{2}); }, "paired_t_test", "needs at least 2");
  expect_invalid([] { paired_t_test(Sample{}, Sample{}); }, "paired_t_test", "treatment has 0 values");
  expect_invalid([] { paired_t_test(Sample{1, 2}, Sample{2, 1}, 1.0); }, "paired_t_test", "confidence");
}

TEST(StatsWelchTTest, SmallSamplesWorkedByHand) {
  // a = {1,2,3,4}: mean 2.5, variance 5/3, squared standard error (5/3) / 4 = 5/12.
  // b = {3,5,7}: mean 5, variance 4, squared standard error 4/3.
  // t = -2.5 / sqrt(5/12 + 4/3) = -2.5 / sqrt(1.75) = -1.889822365046136;
  // dof = 1.75^2 / ((5/12)^2 / 3 + (4/3)^2 / 2) = 3.0625 / 0.9467592592592593 = 3.234718826405868;
  // p = 1 - 2 * (integral of the dof-3.2347 density over [0, 1.8898]) = 0.14847134702688713.
  const WelchTest test = welch_t_test(Sample{1, 2, 3, 4}, Sample{3, 5, 7});
  EXPECT_DOUBLE_EQ(test.mean_difference, -2.5);
  EXPECT_NEAR(test.t, -1.889822365046136, 1e-14);
  EXPECT_NEAR(test.dof, 3.234718826405868, 1e-13);
  EXPECT_NEAR(test.p_value, 0.14847134702688713, 1e-10);
}

TEST(StatsWelchTTest, EqualVariancesAndSizesGiveTwiceNMinusOneDof) {
  // {1,2,3} vs {4,5,6}: variances 1, squared standard errors 1/3 each; t = -3 / sqrt(2/3) = -3.6742346141747673;
  // dof = (2/3)^2 / (2 (1/3)^2 / 2) = 4 = 2 (n - 1). With the dof-4 formula: t^2 = 13.5, s = 1 + 13.5 / 4 = 4.375,
  // u = |t| / sqrt s = 1.7566201313073597, F4 = 1/2 + 0.375 u (1 - 13.5 / 52.5) = 0.98934417943562,
  // p = 2 (1 - F4) = 0.0213116411287566.
  const WelchTest test = welch_t_test(Sample{1, 2, 3}, Sample{4, 5, 6});
  EXPECT_NEAR(test.t, -3.6742346141747673, 1e-14);
  EXPECT_NEAR(test.dof, 4.0, 1e-14);
  const double u = 3.6742346141747673 / std::sqrt(4.375);
  EXPECT_NEAR(test.p_value, 2 * (0.5 - 0.375 * u * (1 - 13.5 / 52.5)), 1e-12);
  // 95% interval: -3 -+ t(0.975, 4) sqrt(2/3), t(0.975, 4) = 2.7764451051977987 (printed tables: 2.776).
  EXPECT_NEAR(test.ci_low, -3 - 2.7764451051977987 * std::sqrt(2.0 / 3.0), 1e-9);
  EXPECT_NEAR(test.ci_high, -3 + 2.7764451051977987 * std::sqrt(2.0 / 3.0), 1e-9);
  // 90%: t(0.95, 4) = 2.1318467863266499 (tables: 2.132).
  const WelchTest narrower = welch_t_test(Sample{1, 2, 3}, Sample{4, 5, 6}, 0.90);
  EXPECT_NEAR(narrower.ci_high, -3 + 2.1318467863266499 * std::sqrt(2.0 / 3.0), 1e-9);
}

TEST(StatsWelchTTest, ConstantSamplesAndInvalidInputs) {
  const WelchTest differ = welch_t_test(Sample{0.1, 0.1, 0.1}, Sample{0.3, 0.3});
  EXPECT_EQ(differ.p_value, 0.0);
  EXPECT_EQ(differ.t, -kInfinity);
  EXPECT_EQ(differ.dof, 3.0);
  // The rounded means of 3 and 4 copies of 0.1 may differ by an ulp; the values do not.
  const WelchTest same = welch_t_test(Sample{0.1, 0.1, 0.1}, Sample{0.1, 0.1, 0.1, 0.1});
  EXPECT_EQ(same.p_value, 1.0);
  EXPECT_EQ(same.mean_difference, 0.0);
  EXPECT_EQ(differ.ci_low, differ.mean_difference);
  EXPECT_EQ(differ.ci_high, differ.mean_difference);
  expect_invalid([] { welch_t_test(Sample{1, 2}, Sample{2, 1}, 1.0); }, "welch_t_test", "confidence");
  expect_invalid([] { welch_t_test(Sample{1}, Sample{1, 2}); }, "welch_t_test", "a has 1 values, needs at least 2");
  expect_invalid([] { welch_t_test(Sample{1, 2}, Sample{}); }, "welch_t_test", "b has 0 values");
}

// ---------------------------------------------------------------------------------------------
// Holm

TEST(StatsHolm, StepDownAdjustmentInInputOrder) {
  // Sorted: 0.005 x 4 = 0.02; 0.01 x 3 = 0.03; 0.03 x 2 = 0.06; 0.04 x 1 = 0.04 -> raised to 0.06 (monotone).
  const std::vector<double> adjusted = holm_adjust(Sample{0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(adjusted.size(), 4u);
  EXPECT_DOUBLE_EQ(adjusted[0], 0.03);
  EXPECT_DOUBLE_EQ(adjusted[1], 0.06);
  EXPECT_DOUBLE_EQ(adjusted[2], 0.06);
  EXPECT_DOUBLE_EQ(adjusted[3], 0.02);
  // Capped at 1: 0.3 x 3 = 0.9; 0.7 x 2 = 1.4 -> 1; 0.8 x 1 -> max(1, 0.8) = 1.
  const std::vector<double> capped = holm_adjust(Sample{0.8, 0.3, 0.7});
  EXPECT_DOUBLE_EQ(capped[0], 1.0);
  EXPECT_DOUBLE_EQ(capped[1], 0.9);
  EXPECT_DOUBLE_EQ(capped[2], 1.0);
  // Ties: 0.02 x 2 = 0.04, 0.02 x 1 -> 0.04; one test is unadjusted; none gives none.
  EXPECT_EQ(holm_adjust(Sample{0.02, 0.02}), (std::vector<double>{0.04, 0.04}));
  EXPECT_EQ(holm_adjust(Sample{0.2}), (std::vector<double>{0.2}));
  EXPECT_TRUE(holm_adjust(Sample{}).empty());
  expect_invalid([] { holm_adjust(Sample{0.1, 1.5}); }, "holm_adjust", "p_values[1]");
  expect_invalid([] { holm_adjust(Sample{std::nan("")}); }, "holm_adjust", "p_values[0]");
}

// ---------------------------------------------------------------------------------------------
// Bootstrap of the mean

TEST(StatsBootstrap, TwoPointSampleGivesTheResamplingDistribution) {
  // x = {0, 1}: a resample's mean is 0, 1/2 or 1 with probabilities 1/4, 1/2, 1/4. With 20000
  // resamples the 5% and 95% quantiles sit inside the runs of 0s and 1s (~5000 each), and the 30%
  // and 70% quantiles inside the run of 1/2s (sorted indices ~5000..15000).
  const Sample x = {0, 1};
  const Interval wide = bootstrap_mean_ci(x, 0.9, 20000, 7);
  EXPECT_EQ(wide.estimate, 0.5);
  EXPECT_EQ(wide.low, 0.0);
  EXPECT_EQ(wide.high, 1.0);
  const Interval narrow = bootstrap_mean_ci(x, 0.4, 20000, 7);
  EXPECT_EQ(narrow.low, 0.5);
  EXPECT_EQ(narrow.high, 0.5);
}

Sample wavy_sample(int n) {
  Sample x(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) x[static_cast<std::size_t>(i)] = std::sin(1.7 * i);  // spread ~0.7 at any n
  return x;
}

TEST(StatsBootstrap, ContainsEstimateShrinksWithNAndMatchesNormalTheory) {
  const Sample small = wavy_sample(10), large = wavy_sample(1000);
  const Interval a = bootstrap_mean_ci(small, 0.95, 2000, 1);
  const Interval b = bootstrap_mean_ci(large, 0.95, 2000, 1);
  EXPECT_DOUBLE_EQ(a.estimate, mean(small));
  EXPECT_LT(a.low, a.estimate);
  EXPECT_GT(a.high, a.estimate);
  EXPECT_LT(b.low, b.estimate);
  EXPECT_GT(b.high, b.estimate);
  // Width ~ 1 / sqrt(n): 100 times the runs, about a tenth of the width.
  EXPECT_LT(b.high - b.low, (a.high - a.low) / 5);
  // At n = 1000 the mean is nearly normal: width ~ 2 x 1.96 sd / sqrt(n) (sd with divisor n, as the bootstrap's).
  const double sd = sample_std(large) * std::sqrt(999.0 / 1000.0);
  EXPECT_NEAR(b.high - b.low, 2 * 1.959963984540054 * sd / std::sqrt(1000.0), 0.08 * (b.high - b.low));
}

TEST(StatsBootstrap, SameSeedSameIntervalBitForBit) {
  const Sample x = wavy_sample(12);
  const Interval first = bootstrap_mean_ci(x, 0.95, 500, 42), again = bootstrap_mean_ci(x, 0.95, 500, 42);
  EXPECT_EQ(first.low, again.low);
  EXPECT_EQ(first.high, again.high);
  const Interval other = bootstrap_mean_ci(x, 0.95, 500, 43);
  EXPECT_TRUE(other.low != first.low || other.high != first.high);
}

TEST(StatsBootstrap, ConstantDataGivesZeroWidth) {
  const Interval interval = bootstrap_mean_ci(Sample(7, 0.1), 0.95, 300, 3);
  EXPECT_EQ(interval.low, interval.estimate);
  EXPECT_EQ(interval.high, interval.estimate);
}

TEST(StatsBootstrap, InvalidInputsThrow) {
  expect_invalid([] { bootstrap_mean_ci(Sample{}, 0.95, 100, 0); }, "bootstrap_mean_ci", "x has 0 values");
  expect_invalid([] { bootstrap_mean_ci(Sample{1, 2}, 0.95, 0, 0); }, "bootstrap_mean_ci", "resamples 0");
  expect_invalid([] { bootstrap_mean_ci(Sample{1, 2}, 0.0, 100, 0); }, "bootstrap_mean_ci", "confidence");
}

// ---------------------------------------------------------------------------------------------
// rliable aggregates

TEST(StatsAggregates, EstimatesPoolRunsOverTasks) {
  // Pooled runs 1..8 -> IQM 4.5 (as iqm above), whichever task they come from.
  EXPECT_DOUBLE_EQ(aggregate_iqm(Tasks{{1, 2, 3}, {4, 5, 6, 7, 8}}, 0.95, 100, 0).estimate, 4.5);
  // Pooled mean (1+2+3+10) / 4 = 4, not the mean of task means (2 + 10) / 2 = 6.
  EXPECT_DOUBLE_EQ(aggregate_mean(Tasks{{1, 2, 3}, {10}}, 0.95, 100, 0).estimate, 4.0);
}

TEST(StatsAggregates, StratifiedResamplesStayWithinTasks) {
  // Constant within each task: every stratified resample is the same pool, so the interval has no
  // width (a bootstrap of the pooled runs would mix 0s and 10s and spread out).
  const Interval mean_interval = aggregate_mean(Tasks{{0, 0, 0}, {10, 10, 10}}, 0.95, 500, 5);
  EXPECT_EQ(mean_interval.estimate, 5.0);
  EXPECT_EQ(mean_interval.low, 5.0);
  EXPECT_EQ(mean_interval.high, 5.0);
  // Pool 1,1,2,2,3,3,4,4: trim 2 each side -> mean(2, 2, 3, 3) = 2.5, for every resample.
  const Interval iqm_interval = aggregate_iqm(Tasks{{1, 1}, {2, 2}, {3, 3}, {4, 4}}, 0.95, 500, 5);
  EXPECT_EQ(iqm_interval.estimate, 2.5);
  EXPECT_EQ(iqm_interval.low, 2.5);
  EXPECT_EQ(iqm_interval.high, 2.5);
}

TEST(StatsAggregates, OneTaskIsThePlainBootstrap) {
  // One stratum draws as bootstrap_mean_ci does, so the intervals agree bit for bit; with 3 runs
  // the IQM trims nothing (floor(3/4) = 0) and equals the mean.
  const Sample runs = {0.2, 0.9, 0.4};
  const Interval plain = bootstrap_mean_ci(runs, 0.9, 1000, 11);
  const Interval by_mean = aggregate_mean(Tasks{runs}, 0.9, 1000, 11);
  const Interval by_iqm = aggregate_iqm(Tasks{runs}, 0.9, 1000, 11);
  EXPECT_EQ(by_mean.low, plain.low);
  EXPECT_EQ(by_mean.high, plain.high);
  EXPECT_EQ(by_iqm.low, plain.low);
  EXPECT_EQ(by_iqm.high, plain.high);
  EXPECT_LT(plain.low, plain.high);
}

TEST(StatsAggregates, IntervalContainsEstimateAndIsReproducible) {
  const Tasks scores = {{45, 52, 61, 38, 50}, {80, 91, 77, 85, 40}, {12, 30, 25, 18, 22}};
  const Interval first = aggregate_iqm(scores, 0.95, 2000, 9), again = aggregate_iqm(scores, 0.95, 2000, 9);
  EXPECT_LT(first.low, first.estimate);
  EXPECT_GT(first.high, first.estimate);
  EXPECT_EQ(first.low, again.low);
  EXPECT_EQ(first.high, again.high);
}

TEST(StatsAggregates, InvalidInputsThrow) {
  expect_invalid([] { aggregate_iqm(Tasks{}, 0.95, 100, 0); }, "aggregate_iqm", "scores_per_task has no tasks");
  expect_invalid([] { aggregate_iqm(Tasks{{1}, {}}, 0.95, 100, 0); }, "aggregate_iqm",
                 "scores_per_task[1] has 0 values");
  expect_invalid([] { aggregate_mean(Tasks{{1, 2}}, 0.95, -1, 0); }, "aggregate_mean", "resamples -1");
  expect_invalid([] { aggregate_mean(Tasks{{1, std::nan("")}}, 0.95, 10, 0); }, "aggregate_mean",
                 "scores_per_task[0][1] is not finite");
}

TEST(StatsProbabilityOfImprovement, MannWhitneyFractionAveragedOverTasks) {
  // Task 1: x = {1,2}, y = {0,2}: 1>0 yes, 1>2 no, 2>0 yes, 2=2 half -> 2.5 / 4 = 0.625.
  EXPECT_DOUBLE_EQ(probability_of_improvement(Tasks{{1, 2}}, Tasks{{0, 2}}, 0.95, 100, 0).estimate, 0.625);
  // Task 2: x = {3}, y = {1,5}: 3>1 yes, 3>5 no -> 1/2. Average (0.625 + 0.5) / 2 = 0.5625;
  // swapped: task 1 1.5 / 4 = 0.375, task 2 0.5 -> 0.4375 = 1 - 0.5625.
  const Tasks x = {{1, 2}, {3}}, y = {{0, 2}, {1, 5}};
  EXPECT_DOUBLE_EQ(probability_of_improvement(x, y, 0.95, 100, 0).estimate, 0.5625);
  EXPECT_DOUBLE_EQ(probability_of_improvement(y, x, 0.95, 100, 0).estimate, 0.4375);
}

TEST(StatsProbabilityOfImprovement, BootstrapResamplesBothSides) {
  // x = {1}, y = {0,2}: y resamples {0,0} (1/4) -> 1, {0,2} or {2,0} (1/2) -> 1/2, {2,2} (1/4) -> 0.
  // With 20000 resamples the 90% interval is [0, 1] and the 40% interval [1/2, 1/2].
  EXPECT_EQ(probability_of_improvement(Tasks{{1}}, Tasks{{0, 2}}, 0.9, 20000, 3).low, 0.0);
  EXPECT_EQ(probability_of_improvement(Tasks{{1}}, Tasks{{0, 2}}, 0.9, 20000, 3).high, 1.0);
  const Interval narrow = probability_of_improvement(Tasks{{1}}, Tasks{{0, 2}}, 0.4, 20000, 3);
  EXPECT_EQ(narrow.estimate, 0.5);
  EXPECT_EQ(narrow.low, 0.5);
  EXPECT_EQ(narrow.high, 0.5);
  // The mirror case resamples x: x = {0,2}, y = {1}, same distribution.
  const Interval mirror = probability_of_improvement(Tasks{{0, 2}}, Tasks{{1}}, 0.9, 20000, 3);
  EXPECT_EQ(mirror.low, 0.0);
  EXPECT_EQ(mirror.high, 1.0);
  // Every x run above every y run in every task: 1 in every resample.
  const Interval dominant = probability_of_improvement(Tasks{{5, 6}, {7}}, Tasks{{1, 2}, {3, 4}}, 0.95, 500, 3);
  EXPECT_EQ(dominant.estimate, 1.0);
  EXPECT_EQ(dominant.low, 1.0);
  EXPECT_EQ(dominant.high, 1.0);
}

TEST(StatsProbabilityOfImprovement, InvalidInputsThrow) {
  expect_invalid([] { probability_of_improvement(Tasks{{1}, {2}}, Tasks{{1}}, 0.95, 100, 0); },
                 "probability_of_improvement", "x_per_task has 2 tasks and y_per_task 1");
  expect_invalid([] { probability_of_improvement(Tasks{{1}}, Tasks{{}}, 0.95, 100, 0); }, "probability_of_improvement",
                 "y_per_task[0] has 0 values");
  expect_invalid([] { probability_of_improvement(Tasks{}, Tasks{}, 0.95, 100, 0); }, "probability_of_improvement",
                 "x_per_task has no tasks");
}

}  // namespace
}  // namespace hipode::stats
