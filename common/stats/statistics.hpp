// Statistics for comparing learners' scores across conditions, datasets and seeds: summaries,
// Student t tests, Holm's correction, and rliable's aggregates (Agarwal et al. 2021) with
// stratified bootstrap intervals. Standard library only; every bootstrap takes its own seed and
// generator, so a report is reproduced bit for bit. Target hipode_stats; include "stats/statistics.hpp".
//
// Every function throws std::invalid_argument, naming itself and the fault, on empty samples,
// mismatched sizes, non-finite values or parameters out of range.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace hipode::stats {

// --- Summaries -------------------------------------------------------------------------------

// Arithmetic mean.
double mean(std::span<const double> x);

// Sample standard deviation (divisor n - 1, the unbiased variance); 0 for a single value.
double sample_std(std::span<const double> x);

// The q-quantile, q in [0, 1], by linear interpolation between order statistics at position
// q (n - 1): numpy's default method ("linear", Hyndman & Fan type 7), so figures match numpy.
double quantile(std::span<const double> x, double q);

// quantile(x, 0.5).
double median(std::span<const double> x);

// Interquartile mean as rliable computes it, scipy.stats.trim_mean(x, 0.25): drop the floor(n / 4)
// lowest and the floor(n / 4) highest values, mean the rest. Robust to outlier runs, yet uses half
// the runs (the median uses one or two), hence rliable's recommended aggregate.
double iqm(std::span<const double> x);

// --- Student t distribution ------------------------------------------------------------------

// P(T <= t) for T ~ Student t with `dof` > 0 degrees of freedom (not necessarily an integer:
// Welch's dof is fractional), from the regularized incomplete beta function. dof = +infinity
// gives the standard normal.
double student_t_cdf(double t, double dof);

// The t with student_t_cdf(t, dof) = p, p in [0, 1] (-inf at 0, +inf at 1), found by bisection on
// the tail probability (accurate far into the tails).
double student_t_quantile(double p, double dof);

// --- Tests on two conditions -----------------------------------------------------------------

// Paired t test of treatment[i] - control[i] (the same seed and dataset under two conditions).
struct PairedTest {
  std::size_t n;
  double mean_difference;  // mean of treatment - control
  double std_difference;   // sample std of the differences
  double t;                // mean / (std / sqrt(n)); +-inf when the std is 0 and the mean is not
  double dof;              // n - 1
  double p_value;          // two-sided
  double ci_low, ci_high;  // t-based interval of the mean difference at the requested confidence
};

// Two-sided paired t test, the paired test that can reach p < 0.05 at five seeds (see README).
// Needs equal sizes and n >= 2. When every difference is equal, p is 0 if they are non-zero and 1
// otherwise, and the interval collapses to the mean difference.
PairedTest paired_t_test(std::span<const double> treatment, std::span<const double> control,
                         double confidence = 0.95);

struct WelchTest {
  double mean_difference;  // mean(a) - mean(b)
  double t;
  double dof;  // Welch-Satterthwaite
  double p_value;  // two-sided
  double ci_low, ci_high;  // Welch interval of the mean difference at the requested confidence
};

// Two-sided Welch t test (unequal variances) of unpaired samples, each of size >= 2 (two learners
// or runs that share no seed). When both samples are constant, p is 0 if the means differ and 1
// otherwise, dof is n_a + n_b - 2 and the interval collapses to the difference.
WelchTest welch_t_test(std::span<const double> a, std::span<const double> b, double confidence = 0.95);

// --- Bootstrap and multiple comparisons ------------------------------------------------------

// A point estimate and a confidence interval around it.
struct Interval {
  double estimate, low, high;
};

// Percentile bootstrap of the mean (of paired differences, typically): `resamples` resamples of x
// with replacement; the interval is the (1 - confidence) / 2 and (1 + confidence) / 2 quantiles
// (numpy-linear, as quantile) of the resampled means. Constant data gives a zero-width interval.
Interval bootstrap_mean_ci(std::span<const double> x, double confidence, int resamples, std::uint64_t seed);

// Holm-Bonferroni step-down adjusted p-values, in the input order: the k-th smallest p (from 0)
// becomes max over j <= k of (m - j) p_(j), capped at 1. Controls the family-wise error over
// several comparisons (datasets, learners) with more power than plain Bonferroni.
std::vector<double> holm_adjust(std::span<const double> p_values);

// --- rliable aggregates over tasks (datasets), each with its runs (seeds) ----------------------
// Tasks may have different numbers of runs. Intervals are percentile intervals of a stratified
// bootstrap: each resample draws runs with replacement within every task independently, so every
// task keeps its weight and the interval reflects run-to-run variability only.

// IQM of all runs pooled over tasks; interval from the IQMs of stratified resamples.
Interval aggregate_iqm(const std::vector<std::vector<double>>& scores_per_task, double confidence, int resamples,
                       std::uint64_t seed);

// Mean of all runs pooled over tasks (as aggregate_iqm, without trimming).
Interval aggregate_mean(const std::vector<std::vector<double>>& scores_per_task, double confidence, int resamples,
                        std::uint64_t seed);

// P(X > Y) as rliable's probability_of_improvement: per task, the Mann-Whitney statistic U / (m n)
// (the fraction of pairs (x_i, y_j) with x_i > y_j, ties counting 1/2), averaged over tasks. The
// interval resamples x's and y's runs independently within every task. x and y need the same tasks.
Interval probability_of_improvement(const std::vector<std::vector<double>>& x_per_task,
                                    const std::vector<std::vector<double>>& y_per_task, double confidence,
                                    int resamples, std::uint64_t seed);

}  // namespace hipode::stats
