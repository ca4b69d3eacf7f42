// In-memory offline dataset of transitions, uniform batch sampling and state
// normalization: the pieces every learner shares (written once, not per algorithm).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "nn/checkpoint.hpp"
#include "nn/rng.hpp"
#include "nn/tensor.hpp"

namespace hipode::nn {

// Flat float arrays, transition i at [i * dim, (i + 1) * dim): i.e. column-major
// (dim x size) matrices, the layout the networks consume. The bus fills this later.
struct TransitionDataset {
  int obs_dim = 0;
  int act_dim = 0;
  std::vector<float> obs;        // (obs_dim x size)
  std::vector<float> actions;    // (act_dim x size)
  std::vector<float> rewards;    // (size)
  std::vector<float> next_obs;   // (obs_dim x size)
  std::vector<float> terminals;  // (size) 1 = true termination (no bootstrap), 0 otherwise

  std::size_t size() const { return rewards.size(); }
  void reserve(std::size_t n);
  void add(const float* o, const float* a, float r, const float* next_o, bool terminal);
  // Throws std::invalid_argument if the arrays disagree with size() and the dims.
  void validate() const;
};

// One training batch, already normalized; columns are samples.
struct Batch {
  Matrix obs;        // (obs_dim x B)
  Matrix actions;    // (act_dim x B)
  RowVector rewards;     // (1 x B)
  Matrix next_obs;   // (obs_dim x B)
  RowVector terminals;   // (1 x B)
  Eigen::Index size() const { return rewards.size(); }
};

// s -> (s - mean) / std with std = dataset std + eps (CORL: eps = 1e-3).
struct StateNormalizer {
  Vector mean;  // (obs_dim)
  Vector std;   // (obs_dim)

  static StateNormalizer identity(int obs_dim);
  static StateNormalizer fit(const TransitionDataset& data, float eps = 1e-3f);
  void apply(MatrixRef obs) const;  // in place, (obs_dim x B)
  void save(CheckpointWriter& writer, const std::string& name) const;
  void load(const CheckpointReader& reader, const std::string& name);
  ParamLayout layout() const;
};

// Uniform with replacement (as CORL's np.random.randint sampling); obs and next_obs normalized.
void sample_batch(const TransitionDataset& data, const StateNormalizer& normalizer, int batch_size, Rng& rng,
                  Batch& batch);

// out (rows x n B): each column of `in` repeated n times consecutively (torch repeat_interleave),
// so sample i's copies are columns [i n, (i + 1) n).
void repeat_columns(Matrix& out, ConstMatrixRef in, int n);

}  // namespace hipode::nn
