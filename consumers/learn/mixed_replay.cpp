#include "learn/mixed_replay.hpp"

#include <cmath>
#include <stdexcept>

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
  nn::TransitionDataset& d = side == DataSide::Real ? real_ : synthetic_;
  const std::size_t n = batch.count;
  // Batches are row-major (count x dim), the replay column-major (dim x size): the same bytes.
  d.obs.insert(d.obs.end(), batch.obs.begin(), batch.obs.begin() + n * batch.obs_dim);
  d.actions.insert(d.actions.end(), batch.actions.begin(), batch.actions.begin() + n * batch.action_dim);
  d.rewards.insert(d.rewards.end(), batch.rewards.begin(), batch.rewards.begin() + n);
  d.next_obs.insert(d.next_obs.end(), batch.next_obs.begin(), batch.next_obs.begin() + n * batch.obs_dim);
  for (std::size_t i = 0; i < n; ++i) d.terminals.push_back(batch.terminals[i] ? 1.0f : 0.0f);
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
