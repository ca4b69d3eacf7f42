// Does HIPODE's learned value pick next states of truly higher value? For dataset states s, the
// augmenter's K CVAE candidates s'_k (drawn as generation draws them) and the data's own s' are
// each set as the simulator's state (tasks::state_from_observation) and rolled out under
// one fixed policy for `horizon` steps; the discounted true return G of each is set beside the
// learned V of the same state. Argmax V is worth its cost only if, among one state's candidates,
// a higher V means a higher G: the within-state rank correlation, how often argmax V is argmax G
// (chance 1/K), and the true return argmax V gains over a random candidate (NoV's pick, 0 in
// expectation) beside the gain V itself promises. A policy is only a yardstick of "value": V is
// the data's (expectile) value, so the figures are about ranking, not about matching numbers.
// Target hipode_value_check; augmenters/README.md, "Value check".
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include <nlohmann/json.hpp>

#include "actors/rollout.hpp"
#include "hipode/hipode_augmenter.hpp"
#include "stats/statistics.hpp"
#include "tasks/task.hpp"

namespace hipode::fidelity {

struct ValueCheckConfig {
  std::size_t states = 500;  // dataset states, evenly spaced over the augmenter's data
  int candidates = 10;       // K per state (HIPODE's default)
  int horizon = 100;         // true-return steps from each state (0.99^100 = 0.37: most of V's weight)
  double discount = 0.99;    // HIPODE's V discount
  int resamples = 10000;     // bootstrap over states
  std::uint64_t seed = 0;    // of the bootstrap and of the noise floor's perturbations
  // The noise floor: K copies of the data's s' perturbed by N(0, (noise_floor x std)^2) per
  // dimension (std of the augmenter's data) are rolled out too. Locomotion with contacts can be
  // chaotic; if states this close differ in G as much as the candidates do, no value could rank
  // the candidates, and the within-state figures measure the dynamics, not V. 0: not measured.
  double noise_floor = 0.001;
  // G of a state as the mean over this many rollouts: the state itself and copies nudged like the
  // noise floor's (needs noise_floor > 0). Where the floor is as wide as the candidates' spread
  // (chaos), averaging over a hair's neighbourhood gives G a value to rank by; 1: one rollout.
  int smoothing = 1;
};

struct ValueCheckReport {
  std::size_t states = 0;          // states measured (those whose every rollout was stable)
  std::size_t unstable_states = 0; // skipped: MuJoCo found one of their states unstable
  int candidates = 0, horizon = 0;
  double discount = 0, noise_floor = 0;
  int smoothing = 1;
  // Within a state's candidates (means over states, with bootstrap CIs over states):
  stats::Interval rank_correlation;  // Spearman of V_k against G_k; states whose G or V are all equal are left out
  std::size_t rank_states = 0;       // states in rank_correlation
  double argmax_is_best = 0;         // share of states where argmax V is argmax G (chance: 1/K)
  stats::Interval true_gain;         // G(argmax V) - mean_k G_k: what selection earns in true return
  stats::Interval best_gain;         // max_k G_k - mean_k G_k: what a perfect ranking would earn
  stats::Interval learned_gain;      // V(argmax V) - mean_k V_k: what V promises for it
  // The spread of G within a state: the candidates', and that of the noise floor's copies (NaN
  // when not measured). spread = the std of the K returns, averaged over states.
  double candidate_spread = 0;
  double floor_spread = 0;
  stats::Interval floor_best_gain;   // max G - mean G over the copies: a perfect ranking's gain from chaos alone
  // Across states, on the data's own next states: does V know a good state from a bad one at all?
  double rank_correlation_real_next = 0;  // Spearman over states of V(s'_data) against G(s'_data)
  double true_mean_real_next = 0;         // mean G(s'_data)
  double true_mean_candidates = 0;        // mean over states of mean_k G_k
  double true_mean_selected = 0;          // mean G(argmax V)
  double unhealthy_candidates = 0;        // share of candidates the health rule calls terminal (G = 0)
  double seconds = 0;
  nlohmann::json to_json() const;
};

// Spearman's rank correlation (average ranks for ties); NaN when x or y is constant or n < 2.
double spearman(const std::vector<double>& x, const std::vector<double>& y);

// The check on `config.states` evenly spaced rows of the augmenter's data. The augmenter must be
// trained (its checkpoint loaded); its RNG advances as generation's would.
ValueCheckReport check_values(augment::Augmenter& augmenter, const std::shared_ptr<const tasks::Task>& task,
                              const actors::Policy& policy, const ValueCheckConfig& config);

}  // namespace hipode::fidelity
