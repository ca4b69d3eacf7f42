#include "stats/statistics.hpp"

#include "nn/rng.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace hipode::stats {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

[[noreturn]] void fail(const char* function, const std::string& what) {
  throw std::invalid_argument(std::string("stats::") + function + ": " + what);
}

void check_sample(std::span<const double> x, const char* function, const char* name, std::size_t min_size = 1) {
  if (x.size() < min_size)
    fail(function, std::string(name) + " has " + std::to_string(x.size()) + " values, needs at least " +
                       std::to_string(min_size));
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i])) fail(function, std::string(name) + "[" + std::to_string(i) + "] is not finite");
}

void check_confidence(double confidence, const char* function) {
  if (!(confidence > 0 && confidence < 1))
    fail(function, "confidence " + std::to_string(confidence) + " is not in (0, 1)");
}

void check_resamples(int resamples, const char* function) {
  if (resamples < 1) fail(function, "resamples " + std::to_string(resamples) + " is not positive");
}

void check_tasks(const std::vector<std::vector<double>>& tasks, const char* function, const char* name) {
  if (tasks.empty()) fail(function, std::string(name) + " has no tasks");
  for (std::size_t t = 0; t < tasks.size(); ++t)
    check_sample(tasks[t], function, (std::string(name) + "[" + std::to_string(t) + "]").c_str());
}

bool all_equal(std::span<const double> x) {
  return std::all_of(x.begin(), x.end(), [&](double v) { return v == x.front(); });
}

double unchecked_mean(std::span<const double> x) {
  return std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
}

// Two-pass sample variance; exactly 0 for constant data (the rounded mean can be an ulp off it),
// so the degenerate cases of the tests are recognised exactly.
double unchecked_variance(std::span<const double> x) {
  if (x.size() < 2 || all_equal(x)) return 0;
  const double m = unchecked_mean(x);
  double squares = 0;
  for (double v : x) squares += (v - m) * (v - m);
  return squares / static_cast<double>(x.size() - 1);
}

// numpy's "linear" quantile of sorted data, with numpy's lerp (exact at both ends of a step).
double sorted_quantile(std::span<const double> sorted, double q) {
  const double position = static_cast<double>(sorted.size() - 1) * q;
  const double below = std::floor(position);
  const auto i = static_cast<std::size_t>(below);
  const double gamma = position - below;
  const double a = sorted[i], b = sorted[std::min(i + 1, sorted.size() - 1)];
  return gamma >= 0.5 ? b - (b - a) * (1 - gamma) : a + (b - a) * gamma;
}

double iqm_in_place(std::vector<double>& x) {
  std::sort(x.begin(), x.end());
  const std::size_t cut = x.size() / 4;  // trim_mean's int(0.25 n)
  return unchecked_mean(std::span<const double>(x).subspan(cut, x.size() - 2 * cut));
}

// Continued fraction of the incomplete beta function (Numerical Recipes' betacf, modified Lentz);
// converges fast for x < (a + 1) / (a + b + 2).
double beta_continued_fraction(double a, double b, double x) {
  constexpr int kMaxIterations = 100000;
  constexpr double kTolerance = 4 * std::numeric_limits<double>::epsilon();
  constexpr double kTiny = 1e-300;  // keeps the Lentz denominators away from 0
  auto guard = [](double v) { return std::abs(v) < kTiny ? kTiny : v; };
  double c = 1;
  double d = 1 / guard(1 - (a + b) * x / (a + 1));
  double h = d;
  for (int m = 1; m <= kMaxIterations; ++m) {
    const double m2 = 2.0 * m;
    const double even = m * (b - m) * x / ((a - 1 + m2) * (a + m2));
    d = 1 / guard(1 + even * d);
    c = guard(1 + even / c);
    h *= d * c;
    const double odd = -(a + m) * (a + b + m) * x / ((a + m2) * (a + 1 + m2));
    d = 1 / guard(1 + odd * d);
    c = guard(1 + odd / c);
    const double step = d * c;
    h *= step;
    if (std::abs(step - 1) < kTolerance) return h;
  }
  throw std::runtime_error("stats: incomplete beta continued fraction did not converge (a = " + std::to_string(a) +
                           ", b = " + std::to_string(b) + ")");
}

// Regularized incomplete beta I_x(a, b); y = 1 - x is passed separately so that neither loses
// digits when computed from the other.
double incomplete_beta(double a, double b, double x, double y) {
  if (x <= 0) return 0;
  if (y <= 0) return 1;
  const double front =
      std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log(y));
  if (x < (a + 1) / (a + b + 2)) return front * beta_continued_fraction(a, b, x) / a;
  return 1 - front * beta_continued_fraction(b, a, y) / b;
}

// P(T > t) for t >= 0: I_{dof/(dof+t^2)}(dof/2, 1/2) / 2, accurate for large t (no 1 - cdf).
double upper_tail(double t, double dof) {
  if (std::isinf(dof)) return 0.5 * std::erfc(t / std::sqrt(2.0));
  const double t2 = t * t;
  if (std::isinf(t2)) return 0;
  return 0.5 * incomplete_beta(dof / 2, 0.5, dof / (dof + t2), t2 / (dof + t2));
}

void check_dof(double dof, const char* function) {
  if (!(dof > 0)) fail(function, "dof " + std::to_string(dof) + " is not positive");
}

double two_sided_p(double t, double dof) { return std::min(1.0, 2 * upper_tail(std::abs(t), dof)); }

// The project's one generator (xoshiro256** through splitmix64), so a bootstrap seed means the
// same stream here as everywhere else.
using Generator = nn::Rng;

// Appends n draws with replacement from x.
void resample_into(std::span<const double> x, Generator& generator, std::vector<double>& out) {
  for (std::size_t i = 0; i < x.size(); ++i) out.push_back(x[std::size_t(generator.below(x.size()))]);
}

// Percentile interval: the (1 -+ confidence) / 2 quantiles of the bootstrap statistics.
Interval percentile_interval(double estimate, std::vector<double>& statistics, double confidence) {
  std::sort(statistics.begin(), statistics.end());
  return {estimate, sorted_quantile(statistics, (1 - confidence) / 2),
          sorted_quantile(statistics, (1 + confidence) / 2)};
}

// Statistic of the pooled runs, and its stratified-bootstrap percentile interval.
template <class PooledStatistic>
Interval stratified_interval(const std::vector<std::vector<double>>& tasks, double confidence, int resamples,
                             std::uint64_t seed, const char* function, PooledStatistic statistic) {
  check_tasks(tasks, function, "scores_per_task");
  check_confidence(confidence, function);
  check_resamples(resamples, function);
  std::vector<double> pooled;
  for (const auto& task : tasks) pooled.insert(pooled.end(), task.begin(), task.end());
  const double estimate = statistic(pooled);
  Generator generator(seed);
  std::vector<double> statistics;
  statistics.reserve(static_cast<std::size_t>(resamples));
  for (int r = 0; r < resamples; ++r) {
    pooled.clear();
    for (const auto& task : tasks) resample_into(task, generator, pooled);
    statistics.push_back(statistic(pooled));
  }
  return percentile_interval(estimate, statistics, confidence);
}

// Mann-Whitney U / (m n); counts doubled so the sum is an exact integer.
double mann_whitney_fraction(std::span<const double> x, std::span<const double> y) {
  std::uint64_t doubled = 0;
  for (double xi : x)
    for (double yj : y) doubled += xi > yj ? 2 : xi == yj ? 1 : 0;
  return static_cast<double>(doubled) / (2.0 * static_cast<double>(x.size()) * static_cast<double>(y.size()));
}

}  // namespace

double mean(std::span<const double> x) {
  check_sample(x, "mean", "x");
  return unchecked_mean(x);
}

double sample_std(std::span<const double> x) {
  check_sample(x, "sample_std", "x");
  return std::sqrt(unchecked_variance(x));
}

double quantile(std::span<const double> x, double q) {
  check_sample(x, "quantile", "x");
  if (!(q >= 0 && q <= 1)) fail("quantile", "q " + std::to_string(q) + " is not in [0, 1]");
  std::vector<double> sorted(x.begin(), x.end());
  std::sort(sorted.begin(), sorted.end());
  return sorted_quantile(sorted, q);
}

double median(std::span<const double> x) {
  check_sample(x, "median", "x");
  std::vector<double> sorted(x.begin(), x.end());
  std::sort(sorted.begin(), sorted.end());
  return sorted_quantile(sorted, 0.5);
}

double iqm(std::span<const double> x) {
  check_sample(x, "iqm", "x");
  std::vector<double> copy(x.begin(), x.end());
  return iqm_in_place(copy);
}

double student_t_cdf(double t, double dof) {
  check_dof(dof, "student_t_cdf");
  if (std::isnan(t)) fail("student_t_cdf", "t is NaN");
  const double tail = upper_tail(std::abs(t), dof);
  return t >= 0 ? 1 - tail : tail;
}

double student_t_quantile(double p, double dof) {
  check_dof(dof, "student_t_quantile");
  if (!(p >= 0 && p <= 1)) fail("student_t_quantile", "p " + std::to_string(p) + " is not in [0, 1]");
  if (p == 0) return -kInfinity;
  if (p == 1) return kInfinity;
  if (p == 0.5) return 0;
  const double tail = p > 0.5 ? 1 - p : p;  // exact for p > 0.5 (Sterbenz)
  // Bracket the root of upper_tail(t) = tail in [low, high], then halve it down to adjacent doubles.
  double low = 0, high = 1;
  while (upper_tail(high, dof) > tail) {
    low = high;
    high *= 2;
  }
  for (;;) {
    const double middle = low + (high - low) / 2;
    if (middle <= low || middle >= high) break;
    (upper_tail(middle, dof) > tail ? low : high) = middle;
  }
  const double t = low + (high - low) / 2;
  return p > 0.5 ? t : -t;
}

PairedTest paired_t_test(std::span<const double> treatment, std::span<const double> control, double confidence) {
  if (treatment.size() != control.size())
    fail("paired_t_test", "treatment has " + std::to_string(treatment.size()) + " values and control " +
                              std::to_string(control.size()));
  check_sample(treatment, "paired_t_test", "treatment", 2);
  check_sample(control, "paired_t_test", "control", 2);
  check_confidence(confidence, "paired_t_test");
  std::vector<double> differences(treatment.size());
  for (std::size_t i = 0; i < differences.size(); ++i) differences[i] = treatment[i] - control[i];
  PairedTest test{};
  test.n = differences.size();
  test.dof = static_cast<double>(test.n - 1);
  test.std_difference = std::sqrt(unchecked_variance(differences));
  if (test.std_difference == 0) {
    // Every difference is the same: no spread to test against, the sign alone decides.
    const double d = differences.front();
    test.mean_difference = d;
    test.t = d == 0 ? 0 : std::copysign(kInfinity, d);
    test.p_value = d == 0 ? 1 : 0;
    test.ci_low = test.ci_high = d;
    return test;
  }
  test.mean_difference = unchecked_mean(differences);
  const double standard_error = test.std_difference / std::sqrt(static_cast<double>(test.n));
  test.t = test.mean_difference / standard_error;
  test.p_value = two_sided_p(test.t, test.dof);
  const double half_width = student_t_quantile((1 + confidence) / 2, test.dof) * standard_error;
  test.ci_low = test.mean_difference - half_width;
  test.ci_high = test.mean_difference + half_width;
  return test;
}

WelchTest welch_t_test(std::span<const double> a, std::span<const double> b, double confidence) {
  check_sample(a, "welch_t_test", "a", 2);
  check_sample(b, "welch_t_test", "b", 2);
  check_confidence(confidence, "welch_t_test");
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  const double va = unchecked_variance(a) / na, vb = unchecked_variance(b) / nb;  // squared standard errors
  WelchTest test{};
  if (va + vb == 0) {
    // Both samples constant: compare their values (exact, unlike the rounded means).
    test.mean_difference = a.front() - b.front();
    test.t = test.mean_difference == 0 ? 0 : std::copysign(kInfinity, test.mean_difference);
    test.dof = na + nb - 2;
    test.p_value = test.mean_difference == 0 ? 1 : 0;
    test.ci_low = test.ci_high = test.mean_difference;
    return test;
  }
  test.mean_difference = unchecked_mean(a) - unchecked_mean(b);
  const double standard_error = std::sqrt(va + vb);
  test.t = test.mean_difference / standard_error;
  test.dof = (va + vb) * (va + vb) / (va * va / (na - 1) + vb * vb / (nb - 1));
  test.p_value = two_sided_p(test.t, test.dof);
  const double half_width = student_t_quantile((1 + confidence) / 2, test.dof) * standard_error;
  test.ci_low = test.mean_difference - half_width;
  test.ci_high = test.mean_difference + half_width;
  return test;
}

Interval bootstrap_mean_ci(std::span<const double> x, double confidence, int resamples, std::uint64_t seed) {
  check_sample(x, "bootstrap_mean_ci", "x");
  check_confidence(confidence, "bootstrap_mean_ci");
  check_resamples(resamples, "bootstrap_mean_ci");
  Generator generator(seed);
  std::vector<double> resample, means;
  resample.reserve(x.size());
  means.reserve(static_cast<std::size_t>(resamples));
  for (int r = 0; r < resamples; ++r) {
    resample.clear();
    resample_into(x, generator, resample);
    means.push_back(unchecked_mean(resample));
  }
  return percentile_interval(unchecked_mean(x), means, confidence);
}

std::vector<double> holm_adjust(std::span<const double> p_values) {
  for (std::size_t i = 0; i < p_values.size(); ++i)
    if (!(p_values[i] >= 0 && p_values[i] <= 1))
      fail("holm_adjust", "p_values[" + std::to_string(i) + "] = " + std::to_string(p_values[i]) +
                              " is not in [0, 1]");
  std::vector<std::size_t> order(p_values.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) { return p_values[i] < p_values[j]; });
  std::vector<double> adjusted(p_values.size());
  double running_max = 0;  // step-down: an adjusted p never falls below a smaller p's
  for (std::size_t k = 0; k < order.size(); ++k) {
    const double factor = static_cast<double>(order.size() - k);
    running_max = std::max(running_max, std::min(1.0, factor * p_values[order[k]]));
    adjusted[order[k]] = running_max;
  }
  return adjusted;
}

Interval aggregate_iqm(const std::vector<std::vector<double>>& scores_per_task, double confidence, int resamples,
                       std::uint64_t seed) {
  return stratified_interval(scores_per_task, confidence, resamples, seed, "aggregate_iqm",
                             [](std::vector<double>& pooled) { return iqm_in_place(pooled); });
}

Interval aggregate_mean(const std::vector<std::vector<double>>& scores_per_task, double confidence, int resamples,
                        std::uint64_t seed) {
  return stratified_interval(scores_per_task, confidence, resamples, seed, "aggregate_mean",
                             [](std::vector<double>& pooled) { return unchecked_mean(pooled); });
}

Interval probability_of_improvement(const std::vector<std::vector<double>>& x_per_task,
                                    const std::vector<std::vector<double>>& y_per_task, double confidence,
                                    int resamples, std::uint64_t seed) {
  const char* function = "probability_of_improvement";
  check_tasks(x_per_task, function, "x_per_task");
  check_tasks(y_per_task, function, "y_per_task");
  if (x_per_task.size() != y_per_task.size())
    fail(function, "x_per_task has " + std::to_string(x_per_task.size()) + " tasks and y_per_task " +
                       std::to_string(y_per_task.size()));
  check_confidence(confidence, function);
  check_resamples(resamples, function);
  const double tasks = static_cast<double>(x_per_task.size());
  double estimate = 0;
  for (std::size_t t = 0; t < x_per_task.size(); ++t) estimate += mann_whitney_fraction(x_per_task[t], y_per_task[t]);
  estimate /= tasks;
  Generator generator(seed);
  std::vector<double> x, y, statistics;
  statistics.reserve(static_cast<std::size_t>(resamples));
  for (int r = 0; r < resamples; ++r) {
    double sum = 0;
    for (std::size_t t = 0; t < x_per_task.size(); ++t) {
      x.clear();
      y.clear();
      resample_into(x_per_task[t], generator, x);
      resample_into(y_per_task[t], generator, y);
      sum += mann_whitney_fraction(x, y);
    }
    statistics.push_back(sum / tasks);
  }
  return percentile_interval(estimate, statistics, confidence);
}

}  // namespace hipode::stats
