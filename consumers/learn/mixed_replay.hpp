// The learner's replay: real and synthetic transitions kept apart, so that every batch holds
// exactly round(synthetic_share * B) synthetic samples (HIPODE trains on a low, fixed synthetic
// portion) and the rest real, each drawn uniformly with replacement from its side. Both sides
// grow while training as batches keep arriving; sampling always sees everything added so far.
// Once every stream is complete, canonicalize() puts each side in an order fixed by the data
// alone, so the same transitions give the same run whatever vendors, shards or arrival order
// brought them (a learner that trains while data still streams stays order-dependent).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "bus/messages.hpp"
#include "nn/learners/replay.hpp"

namespace hipode::learn {

enum class DataSide { Real, Synthetic };

class MixedReplay {
 public:
  MixedReplay(int obs_dim, int act_dim, double synthetic_share);

  // Capacity for that many transitions per side, so growth does not reallocate on the way.
  void reserve(std::size_t real, std::size_t synthetic);
  // Appends a batch's transitions (its dims must be the replay's: checked, std::invalid_argument).
  // D4RL semantics: terminals stop bootstrapping, timeouts do not (CORL ignores them too).
  void add(const msg::TransitionBatch& batch, DataSide side);

  // Synthetic samples in a batch of `batch_size`: round(share * B); 0 while there is no synthetic
  // data, B while there is no real data (the caller waits for real data before training).
  int synthetic_in_batch(int batch_size) const;
  bool can_sample(int batch_size) const;
  // Fills `batch` (reshaped only when B changes: no allocation in steady state): the first
  // B - k columns real, the last k synthetic; obs and next_obs normalized by `normalizer`.
  void sample(const nn::StateNormalizer& normalizer, int batch_size, nn::Rng& rng, nn::Batch& batch) const;

  // Sorts each side's rows by (XXH3-64 of the row's bytes, then the bytes): an order that
  // depends on the multiset of rows only. Identical rows are interchangeable, so ties need no rule.
  void canonicalize();
  // Keeps the first n synthetic rows (after canonicalize(): a subsample fixed by the data alone),
  // so every condition can train on the same amount; std::invalid_argument if there are fewer.
  void limit_synthetic(std::size_t n);
  // XXH3-64 over both sides' rows in their current order (a resumed run checks it has the same data).
  std::uint64_t content_digest() const;

  const nn::TransitionDataset& real() const { return real_; }
  const nn::TransitionDataset& synthetic() const { return synthetic_; }
  double synthetic_share() const { return synthetic_share_; }
  int obs_dim() const { return real_.obs_dim; }
  int act_dim() const { return real_.act_dim; }

 private:
  nn::TransitionDataset real_, synthetic_;
  double synthetic_share_;
};

// The state normalizer of a run: the real stream's description (obs_mean, obs_std + eps, as CORL's
// compute_mean_std + normalize_states), else fitted on the real data at hand. `source` says which.
nn::StateNormalizer real_stream_normalizer(const std::optional<msg::DatasetDescription>& description,
                                           const nn::TransitionDataset& real, std::string& source, float eps = 1e-3f);

}  // namespace hipode::learn
