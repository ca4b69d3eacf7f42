#include "fidelity/value_check.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "fidelity/fidelity.hpp"
#include "method_support.hpp"
#include "nn/rng.hpp"

namespace hipode::fidelity {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Average ranks (1-based), ties sharing the mean of their positions.
std::vector<double> ranks(const std::vector<double>& x) {
  std::vector<std::size_t> order(x.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return x[a] < x[b]; });
  std::vector<double> r(x.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && x[order[j + 1]] == x[order[i]]) ++j;
    const double average = (static_cast<double>(i) + static_cast<double>(j)) / 2.0 + 1.0;
    for (std::size_t k = i; k <= j; ++k) r[order[k]] = average;
    i = j + 1;
  }
  return r;
}

stats::Interval mean_ci(const std::vector<double>& x, const ValueCheckConfig& c) {
  if (x.empty()) return {kNaN, kNaN, kNaN};
  return stats::bootstrap_mean_ci(x, 0.95, c.resamples, c.seed);
}

double population_std(const std::vector<double>& x) {
  const double mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
  double sum = 0;
  for (const double v : x) sum += (v - mean) * (v - mean);
  return std::sqrt(sum / static_cast<double>(x.size()));
}

nlohmann::json interval_json(const stats::Interval& i) {
  return {{"mean", i.estimate}, {"ci95", {i.low, i.high}}};
}

}  // namespace

double spearman(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) throw std::invalid_argument("spearman: x and y differ in length");
  if (x.size() < 2) return kNaN;
  const std::vector<double> rx = ranks(x), ry = ranks(y);
  const double mean = (static_cast<double>(x.size()) + 1.0) / 2.0;
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (rx[i] - mean) * (ry[i] - mean);
    sxx += (rx[i] - mean) * (rx[i] - mean);
    syy += (ry[i] - mean) * (ry[i] - mean);
  }
  if (sxx == 0 || syy == 0) return kNaN;
  return sxy / std::sqrt(sxx * syy);
}

nlohmann::json ValueCheckReport::to_json() const {
  return {{"states", states},
          {"unstable_states", unstable_states},
          {"candidates", candidates},
          {"horizon", horizon},
          {"discount", discount},
          {"within_state",
           {{"rank_correlation", interval_json(rank_correlation)},
            {"rank_states", rank_states},
            {"argmax_is_best", argmax_is_best},
            {"argmax_is_best_by_chance", candidates > 0 ? 1.0 / candidates : kNaN},
            {"true_gain", interval_json(true_gain)},
            {"best_gain", interval_json(best_gain)},
            {"learned_gain", interval_json(learned_gain)},
            {"candidate_spread", candidate_spread}}},
          {"smoothing", smoothing},
          {"noise_floor", {{"scale", noise_floor}, {"spread", floor_spread}, {"best_gain", interval_json(floor_best_gain)}}},
          {"real_next",
           {{"rank_correlation", rank_correlation_real_next}, {"true_mean", true_mean_real_next}}},
          {"true_mean_candidates", true_mean_candidates},
          {"true_mean_selected", true_mean_selected},
          {"unhealthy_candidates", unhealthy_candidates},
          {"seconds", seconds}};
}

ValueCheckReport check_values(augment::Augmenter& augmenter, const std::shared_ptr<const tasks::Task>& task,
                              const actors::Policy& policy, const ValueCheckConfig& config) {
  const auto start = std::chrono::steady_clock::now();
  const nn::TransitionDataset& data = augmenter.data();
  const std::size_t obs_dim = static_cast<std::size_t>(data.obs_dim);
  if (obs_dim != static_cast<std::size_t>(task->observation_dim()))
    throw std::invalid_argument("the augmenter's data has observations of " + std::to_string(obs_dim) +
                                " dims; task '" + task->name() + "' has " + std::to_string(task->observation_dim()));
  if (config.candidates < 2 || config.horizon < 1 || config.states < 1 || config.smoothing < 1)
    throw std::invalid_argument("value check: candidates must be >= 2, horizon, states and smoothing >= 1");
  if (config.smoothing > 1 && !(config.noise_floor > 0))
    throw std::invalid_argument("value check: smoothing nudges copies by the noise floor's scale; give noise_floor > 0");
  const int K = config.candidates;
  const std::vector<std::size_t> rows = evenly_spaced_rows(data.size(), config.states);

  ValueCheckReport report;
  report.candidates = K;
  report.horizon = config.horizon;
  report.discount = config.discount;
  report.noise_floor = config.noise_floor;
  report.smoothing = config.smoothing;
  nn::Vector data_mean, data_std;
  augment::row_stats(data.obs.data(), data.obs_dim, data.size(), data_mean, data_std);
  nn::Rng floor_rng(config.seed ^ 0x6E6F697365ULL), smoothing_rng(config.seed ^ 0x736D6F6F7468ULL);
  std::vector<float> copy(obs_dim), nudged(obs_dim);
  // x nudged by N(0, (noise_floor x std)^2) per dimension, into out.
  auto nudge = [&](std::span<const float> x, nn::Rng& rng, std::vector<float>& out) {
    for (std::size_t d = 0; d < obs_dim; ++d)
      out[d] = x[d] + static_cast<float>(config.noise_floor) * data_std(static_cast<Eigen::Index>(d)) * rng.normal();
  };
  // G of x: one rollout, or the mean over x and smoothing - 1 nudged copies; nullopt if any is unstable.
  tasks::Episode episode(task);
  auto g_of = [&](std::span<const float> x) -> std::optional<double> {
    std::optional<double> sum = actors::true_return(episode, policy, x, config.horizon, config.discount);
    for (int m = 1; m < config.smoothing; ++m) {
      nudge(x, smoothing_rng, nudged);
      const std::optional<double> g = actors::true_return(episode, policy, nudged, config.horizon, config.discount);
      sum = sum && g ? std::optional<double>(*sum + *g) : std::nullopt;
    }
    return sum ? std::optional<double>(*sum / config.smoothing) : std::nullopt;
  };
  const tasks::TaskFacts& facts = task->facts();
  std::vector<double> qpos(static_cast<std::size_t>(task->nq())), qvel(static_cast<std::size_t>(task->nv()));
  std::vector<double> rank_corr, argmax_best, true_gain, best_gain, learned_gain;
  std::vector<double> v_real_next, g_real_next, g_candidates_mean, g_selected, candidate_spread, floor_spread,
      floor_best_gain;
  std::size_t unhealthy = 0, candidates_seen = 0;
  const std::size_t chunk = 64;
  for (std::size_t first = 0; first < rows.size(); first += chunk) {
    const std::size_t m = std::min(chunk, rows.size() - first);
    nn::Matrix s(obs_dim, m), s_next(obs_dim, m);
    for (std::size_t i = 0; i < m; ++i) {
      s.col(static_cast<Eigen::Index>(i)) = Eigen::Map<const nn::Vector>(&data.obs[rows[first + i] * obs_dim], obs_dim);
      s_next.col(static_cast<Eigen::Index>(i)) =
          Eigen::Map<const nn::Vector>(&data.next_obs[rows[first + i] * obs_dim], obs_dim);
    }
    const nn::Matrix cand = augmenter.propose(s, K);
    const nn::RowVector v_cand = augmenter.value(cand), v_next = augmenter.value(s_next);
    for (std::size_t i = 0; i < m; ++i) {
      const auto col = static_cast<Eigen::Index>(i);
      const std::optional<double> g_next = g_of({s_next.col(col).data(), obs_dim});
      std::vector<double> g(K), v(K);
      bool stable = g_next.has_value();
      for (int k = 0; k < K && stable; ++k) {
        const auto c = static_cast<Eigen::Index>(i * K + k);
        const std::optional<double> gk = g_of({cand.col(c).data(), obs_dim});
        stable = gk.has_value();
        g[k] = gk.value_or(kNaN);
        v[k] = v_cand(c);
      }
      // The noise floor: the data's s' nudged by a hair, K times (drawn whether or not the state
      // turns out stable, so the floor's draws of one state do not depend on another's stability;
      // smoothing's draws follow the rollouts made, an unstable state's fewer).
      std::vector<double> g_floor;
      if (config.noise_floor > 0) {
        g_floor.resize(K);
        for (int k = 0; k < K; ++k) {
          nudge({s_next.col(col).data(), obs_dim}, floor_rng, copy);
          if (!stable) continue;
          const std::optional<double> gk = g_of(copy);
          stable = gk.has_value();
          g_floor[k] = gk.value_or(kNaN);
        }
      }
      if (!stable) {
        ++report.unstable_states;
        continue;
      }
      if (!g_floor.empty()) {
        floor_spread.push_back(population_std(g_floor));
        floor_best_gain.push_back(*std::max_element(g_floor.begin(), g_floor.end()) -
                                  std::accumulate(g_floor.begin(), g_floor.end(), 0.0) / K);
      }
      candidate_spread.push_back(population_std(g));
      for (int k = 0; k < K; ++k) {
        tasks::state_from_observation({cand.col(static_cast<Eigen::Index>(i * K + k)).data(), obs_dim}, qpos, qvel);
        unhealthy += facts.terminate_when_unhealthy && !tasks::is_healthy(facts, qpos, qvel);
      }
      candidates_seen += static_cast<std::size_t>(K);
      const int selected = static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
      const double best = *std::max_element(g.begin(), g.end());
      const double g_mean = std::accumulate(g.begin(), g.end(), 0.0) / K;
      const double v_mean = std::accumulate(v.begin(), v.end(), 0.0) / K;
      const double r = spearman(v, g);
      if (std::isfinite(r)) rank_corr.push_back(r);
      argmax_best.push_back(g[selected] == best ? 1.0 : 0.0);
      true_gain.push_back(g[selected] - g_mean);
      best_gain.push_back(best - g_mean);
      learned_gain.push_back(v[selected] - v_mean);
      v_real_next.push_back(v_next(col));
      g_real_next.push_back(*g_next);
      g_candidates_mean.push_back(g_mean);
      g_selected.push_back(g[selected]);
    }
  }
  report.states = true_gain.size();
  report.rank_states = rank_corr.size();
  report.rank_correlation = mean_ci(rank_corr, config);
  report.true_gain = mean_ci(true_gain, config);
  report.best_gain = mean_ci(best_gain, config);
  report.learned_gain = mean_ci(learned_gain, config);
  report.floor_best_gain = mean_ci(floor_best_gain, config);
  auto mean_of = [](const std::vector<double>& x) {
    return x.empty() ? kNaN : std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
  };
  report.argmax_is_best = mean_of(argmax_best);
  report.candidate_spread = mean_of(candidate_spread);
  report.floor_spread = mean_of(floor_spread);
  report.rank_correlation_real_next = report.states >= 2 ? spearman(v_real_next, g_real_next) : kNaN;
  report.true_mean_real_next = mean_of(g_real_next);
  report.true_mean_candidates = mean_of(g_candidates_mean);
  report.true_mean_selected = mean_of(g_selected);
  report.unhealthy_candidates =
      candidates_seen ? static_cast<double>(unhealthy) / static_cast<double>(candidates_seen) : kNaN;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace hipode::fidelity
