#include "learn/mixed_replay.hpp"

#include <xxhash.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>

#include "streaming/transition_rows.hpp"

namespace hipode::learn {

MixedReplay::MixedReplay(int obs_dim, int act_dim, double synthetic_share) : synthetic_share_(synthetic_share) {
  if (obs_dim <= 0 || act_dim <= 0) throw std::invalid_argument("MixedReplay: dims must be positive");
  if (!(synthetic_share >= 0.0 && synthetic_share <= 1.0))
    throw std::invalid_argument("MixedReplay: synthetic share must lie in [0, 1]");
  real_.obs_dim = synthetic_.obs_dim = obs_dim;
  real_.act_dim = synthetic_.act_dim = act_dim;
}

void MixedReplay::reserve(std::size_t real, std::size_t synthetic) {
  real_.reserve(real);
  synthetic_.reserve(synthetic);
}

void MixedReplay::add(const msg::TransitionBatch& batch, DataSide side) {
  if (int(batch.obs_dim) != obs_dim() || int(batch.action_dim) != act_dim())
    throw std::invalid_argument("MixedReplay: batch dims " + std::to_string(batch.obs_dim) + "/" +
                                std::to_string(batch.action_dim) + ", replay dims " + std::to_string(obs_dim()) + "/" +
                                std::to_string(act_dim()));
  streaming::append_batch(batch, side == DataSide::Real ? real_ : synthetic_);
}

namespace {

// Row i of `d` as one contiguous record: obs, action, reward, next obs, terminal.
void row_bytes(const nn::TransitionDataset& d, std::size_t i, std::vector<float>& out) {
  const std::size_t od = std::size_t(d.obs_dim), ad = std::size_t(d.act_dim);
  out.resize(2 * od + ad + 2);
  float* p = out.data();
  std::memcpy(p, d.obs.data() + i * od, od * sizeof(float));
  std::memcpy(p + od, d.actions.data() + i * ad, ad * sizeof(float));
  p[od + ad] = d.rewards[i];
  std::memcpy(p + od + ad + 1, d.next_obs.data() + i * od, od * sizeof(float));
  p[2 * od + ad + 1] = d.terminals[i];
}

void canonicalize_rows(nn::TransitionDataset& d) {
  const std::size_t n = d.size(), od = std::size_t(d.obs_dim), ad = std::size_t(d.act_dim);
  std::vector<std::uint64_t> hashes(n);
  std::vector<float> row, other;
  for (std::size_t i = 0; i < n; ++i) {
    row_bytes(d, i, row);
    hashes[i] = XXH3_64bits(row.data(), row.size() * sizeof(float));
  }
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (hashes[a] != hashes[b]) return hashes[a] < hashes[b];
    row_bytes(d, a, row);
    row_bytes(d, b, other);
    return std::memcmp(row.data(), other.data(), row.size() * sizeof(float)) < 0;
  });
  nn::TransitionDataset sorted;
  sorted.obs_dim = d.obs_dim;
  sorted.act_dim = d.act_dim;
  sorted.reserve(n);
  for (const std::size_t i : order)
    sorted.add(d.obs.data() + i * od, d.actions.data() + i * ad, d.rewards[i], d.next_obs.data() + i * od,
               d.terminals[i] != 0.0f);
  d = std::move(sorted);
}

}  // namespace

void MixedReplay::canonicalize() {
  canonicalize_rows(real_);
  canonicalize_rows(synthetic_);
}

void MixedReplay::limit_synthetic(std::size_t n) {
  nn::TransitionDataset& d = synthetic_;
  if (d.size() < n)
    throw std::invalid_argument("MixedReplay: " + std::to_string(n) + " synthetic transitions asked for, " +
                                std::to_string(d.size()) + " at hand");
  const std::size_t od = std::size_t(d.obs_dim), ad = std::size_t(d.act_dim);
  d.obs.resize(n * od);
  d.actions.resize(n * ad);
  d.rewards.resize(n);
  d.next_obs.resize(n * od);
  d.terminals.resize(n);
}

std::uint64_t MixedReplay::content_digest() const {
  XXH3_state_t* state = XXH3_createState();
  XXH3_64bits_reset(state);
  for (const nn::TransitionDataset* d : {&real_, &synthetic_}) {
    const std::uint64_t n = d->size();
    XXH3_64bits_update(state, &n, sizeof n);
    for (const std::vector<float>* a : {&d->obs, &d->actions, &d->rewards, &d->next_obs, &d->terminals})
      XXH3_64bits_update(state, a->data(), a->size() * sizeof(float));
  }
  const std::uint64_t digest = XXH3_64bits_digest(state);
  XXH3_freeState(state);
  return digest;
}

int MixedReplay::synthetic_in_batch(int batch_size) const {
  if (synthetic_.size() == 0) return 0;
  const int k = static_cast<int>(std::lround(synthetic_share_ * batch_size));
  if (real_.size() == 0) return batch_size;
  return std::min(k, batch_size);
}

bool MixedReplay::can_sample(int batch_size) const {
  const int k = synthetic_in_batch(batch_size);
  return batch_size > 0 && (k == batch_size || real_.size() > 0) && (k == 0 || synthetic_.size() > 0);
}

void MixedReplay::sample(const nn::StateNormalizer& normalizer, int batch_size, nn::Rng& rng, nn::Batch& batch) const {
  if (!can_sample(batch_size)) throw std::logic_error("MixedReplay::sample: no data to sample from");
  const int od = obs_dim(), ad = act_dim();
  nn::ensure_shape(batch.obs, od, batch_size);
  nn::ensure_shape(batch.actions, ad, batch_size);
  nn::ensure_shape(batch.next_obs, od, batch_size);
  if (batch.rewards.size() != batch_size) batch.rewards.resize(batch_size);
  if (batch.terminals.size() != batch_size) batch.terminals.resize(batch_size);
  const int synthetic_columns = synthetic_in_batch(batch_size);
  const int real_columns = batch_size - synthetic_columns;
  for (int c = 0; c < batch_size; ++c) {
    const nn::TransitionDataset& d = c < real_columns ? real_ : synthetic_;
    const std::size_t i = rng.below(d.size());
    batch.obs.col(c) = nn::ConstVectorMap(d.obs.data() + i * od, od);
    batch.actions.col(c) = nn::ConstVectorMap(d.actions.data() + i * ad, ad);
    batch.next_obs.col(c) = nn::ConstVectorMap(d.next_obs.data() + i * od, od);
    batch.rewards(c) = d.rewards[i];
    batch.terminals(c) = d.terminals[i];
  }
  normalizer.apply(batch.obs);
  normalizer.apply(batch.next_obs);
}

nn::StateNormalizer real_stream_normalizer(const std::optional<msg::DatasetDescription>& description,
                                           const nn::TransitionDataset& real, std::string& source, float eps) {
  const std::size_t od = static_cast<std::size_t>(real.obs_dim);
  if (description && description->obs_mean.size() == od && description->obs_std.size() == od) {
    nn::StateNormalizer n = nn::StateNormalizer::identity(real.obs_dim);
    for (std::size_t i = 0; i < od; ++i) {
      n.mean(Eigen::Index(i)) = description->obs_mean[i];
      n.std(Eigen::Index(i)) = description->obs_std[i] + eps;
    }
    source = "description of stream '" + description->stream + "' (" + std::to_string(description->transition_count) +
             " transitions)";
    return n;
  }
  source = "fitted on the " + std::to_string(real.size()) + " real transitions received at training start";
  return nn::StateNormalizer::fit(real, eps);
}

}  // namespace hipode::learn
