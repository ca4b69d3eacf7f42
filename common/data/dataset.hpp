#pragma once
// An in-memory offline-RL dataset in D4RL's layout: one row per transition, row-major arrays.
// Row i: observations[i] --actions[i]--> next_observations[i], rewards[i];
// terminals[i] = the task's termination rule fired (no bootstrap), timeouts[i] = the step limit
// was reached (bootstrap through it). infos/qpos[i], infos/qvel[i] are the MuJoCo state at
// observations[i] (kept in f64 so a state can be restored exactly; D4RL's own files use f32).

#include <cstddef>
#include <cstdint>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace hipode::data {

using MetadataValue = std::variant<std::string, std::int64_t, double>;
std::string to_string(const MetadataValue& value);

struct DatasetShape {
  std::size_t observation_dim = 0;
  std::size_t action_dim = 0;
  std::size_t qpos_dim = 0;  // 0: no infos/qpos
  std::size_t qvel_dim = 0;  // 0: no infos/qvel
  bool operator==(const DatasetShape&) const = default;
};

// One transition as views, for appending.
struct TransitionView {
  std::span<const float> observation;       // (observation_dim)
  std::span<const float> action;            // (action_dim)
  float reward = 0;
  bool terminal = false;
  bool timeout = false;
  std::span<const float> next_observation;  // (observation_dim)
  std::span<const double> qpos;             // (qpos_dim) or empty when qpos_dim == 0
  std::span<const double> qvel;             // (qvel_dim) or empty when qvel_dim == 0
};

struct Dataset {
  DatasetShape shape;
  std::vector<float> observations;         // (N x observation_dim)
  std::vector<float> actions;              // (N x action_dim)
  std::vector<float> rewards;              // (N)
  std::vector<std::uint8_t> terminals;     // (N) 0 or 1
  std::vector<std::uint8_t> timeouts;      // (N) 0 or 1
  std::vector<float> next_observations;    // (N x observation_dim)
  std::vector<double> qpos;                // (N x qpos_dim)
  std::vector<double> qvel;                // (N x qvel_dim)
  std::map<std::string, MetadataValue> metadata;

  Dataset() = default;
  explicit Dataset(DatasetShape s) : shape(s) {}

  std::size_t size() const { return rewards.size(); }
  // Throws std::invalid_argument if a view's length does not fit the shape.
  void append(const TransitionView& transition);
  // Rows [begin, end) with the same shape and metadata.
  Dataset slice(std::size_t begin, std::size_t end) const;
  // Appends the rows of other (same shape); metadata of this dataset is kept.
  void append_rows(const Dataset& other);
  // Throws std::invalid_argument naming the array whose length does not fit size() and shape.
  void check_consistent() const;

  std::span<const float> observation(std::size_t i) const {
    return {observations.data() + i * shape.observation_dim, shape.observation_dim};
  }
  std::span<const float> action(std::size_t i) const {
    return {actions.data() + i * shape.action_dim, shape.action_dim};
  }
  std::span<const float> next_observation(std::size_t i) const {
    return {next_observations.data() + i * shape.observation_dim, shape.observation_dim};
  }
};

// Rows [begin, end) of one episode; an episode ends after a row with terminal or timeout set.
struct EpisodeRange {
  std::size_t begin = 0;
  std::size_t end = 0;
  bool terminal = false;  // last row is a terminal (fell)
  bool timeout = false;   // last row is a time-out (step limit)
  std::size_t size() const { return end - begin; }
  // False only for a trailing episode cut off by the end of the data (no flag on its last row).
  bool complete() const { return terminal || timeout; }
  bool operator==(const EpisodeRange&) const = default;
};

// Episode boundaries from terminals | timeouts; the trailing rows after the last flag, if any,
// form a last, incomplete episode. terminals and timeouts must have the same length.
std::vector<EpisodeRange> segment_episodes(std::span<const std::uint8_t> terminals,
                                           std::span<const std::uint8_t> timeouts);
inline std::vector<EpisodeRange> segment_episodes(const Dataset& d) {
  return segment_episodes(d.terminals, d.timeouts);
}

// D4RL's qlearning_dataset (terminate_on_end=False) for data without next_observations:
// row i gets next_observations = observations[i + 1]; rows with timeouts[i] set are dropped
// (their successor is the next episode's start), and so is the last row (no successor).
// Terminal rows are kept (their next observation is never bootstrapped from). Unlike D4RL, the
// kept row just before a dropped time-out row is marked as a time-out (its next observation is
// still inside the episode), so segment_episodes keeps the episode boundaries.
// Its metadata gains "next_observations" = "derived: qlearning_dataset".
Dataset qlearning_dataset(const Dataset& without_next);

}  // namespace hipode::data
