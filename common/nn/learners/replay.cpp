#include "nn/learners/replay.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace hipode::nn {

void TransitionDataset::reserve(std::size_t n) {
  obs.reserve(n * obs_dim);
  actions.reserve(n * act_dim);
  rewards.reserve(n);
  next_obs.reserve(n * obs_dim);
  terminals.reserve(n);
}

void TransitionDataset::add(const float* o, const float* a, float r, const float* next_o, bool terminal) {
  obs.insert(obs.end(), o, o + obs_dim);
  actions.insert(actions.end(), a, a + act_dim);
  rewards.push_back(r);
  next_obs.insert(next_obs.end(), next_o, next_o + obs_dim);
  terminals.push_back(terminal ? 1.0f : 0.0f);
}

void TransitionDataset::validate() const {
  const std::size_t n = size();
  auto check = [&](const std::vector<float>& v, std::size_t want, const char* name) {
    if (v.size() != want)
      throw std::invalid_argument(std::string("TransitionDataset: ") + name + " has " + std::to_string(v.size()) +
                                  " floats, expected " + std::to_string(want));
  };
  if (obs_dim <= 0 || act_dim <= 0) throw std::invalid_argument("TransitionDataset: dims not set");
  if (n == 0) throw std::invalid_argument("TransitionDataset: empty");
  check(obs, n * obs_dim, "obs");
  check(actions, n * act_dim, "actions");
  check(next_obs, n * obs_dim, "next_obs");
  check(terminals, n, "terminals");
}

StateNormalizer StateNormalizer::identity(int obs_dim) {
  return {Vector::Zero(obs_dim), Vector::Ones(obs_dim)};
}

StateNormalizer StateNormalizer::fit(const TransitionDataset& data, float eps) {
  data.validate();
  // Statistics of `obs` only, as CORL's compute_mean_std(dataset["observations"]); in double.
  ConstMatrixMap obs(data.obs.data(), data.obs_dim, static_cast<Eigen::Index>(data.size()));
  // Each row summed over the columns in order (Eigen's rowwise() sums in an order that depends on
  // the build's vector width: nn/portable_math.hpp).
  const Eigen::MatrixXd o = obs.cast<double>();
  const double count = static_cast<double>(o.cols());
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(o.rows());
  for (Eigen::Index c = 0; c < o.cols(); ++c) mean += o.col(c);
  mean /= count;
  // Population std (numpy's default ddof=0).
  Eigen::VectorXd var = Eigen::VectorXd::Zero(o.rows());
  for (Eigen::Index c = 0; c < o.cols(); ++c) var += (o.col(c) - mean).array().square().matrix();
  var /= count;
  StateNormalizer n;
  n.mean = mean.cast<float>();
  n.std = (var.array().sqrt() + eps).cast<float>().matrix();
  return n;
}

void StateNormalizer::apply(MatrixRef obs) const {
  obs = ((obs.colwise() - mean).array().colwise() / std.array()).matrix();
}

ParamLayout StateNormalizer::layout() const {
  ParamLayout layout;
  layout.add("mean", static_cast<int>(mean.size()), 1);
  layout.add("std", static_cast<int>(std.size()), 1);
  return layout;
}

void StateNormalizer::save(CheckpointWriter& writer, const std::string& name) const {
  const ParamLayout l = layout();
  Vector block = Vector::Zero(static_cast<Eigen::Index>(l.size()));
  block.segment(static_cast<Eigen::Index>(l.view(0).offset), mean.size()) = mean;
  block.segment(static_cast<Eigen::Index>(l.view(1).offset), std.size()) = std;
  writer.add_block(name, l, block);
}

void StateNormalizer::load(const CheckpointReader& reader, const std::string& name) {
  const ParamLayout l = layout();
  Vector block;
  reader.read_block(name, l, block);
  mean = block.segment(static_cast<Eigen::Index>(l.view(0).offset), mean.size());
  std = block.segment(static_cast<Eigen::Index>(l.view(1).offset), std.size());
}

void sample_batch(const TransitionDataset& data, const StateNormalizer& normalizer, int batch_size, Rng& rng,
                  Batch& batch) {
  const int od = data.obs_dim, ad = data.act_dim;
  ensure_shape(batch.obs, od, batch_size);
  ensure_shape(batch.actions, ad, batch_size);
  ensure_shape(batch.next_obs, od, batch_size);
  batch.rewards.resize(batch_size);
  batch.terminals.resize(batch_size);
  const std::size_t n = data.size();
  for (int c = 0; c < batch_size; ++c) {
    const std::size_t i = rng.below(n);
    batch.obs.col(c) = ConstVectorMap(data.obs.data() + i * od, od);
    batch.actions.col(c) = ConstVectorMap(data.actions.data() + i * ad, ad);
    batch.next_obs.col(c) = ConstVectorMap(data.next_obs.data() + i * od, od);
    batch.rewards(c) = data.rewards[i];
    batch.terminals(c) = data.terminals[i];
  }
  normalizer.apply(batch.obs);
  normalizer.apply(batch.next_obs);
}

void repeat_columns(Matrix& out, ConstMatrixRef in, int n) {
  ensure_shape(out, in.rows(), in.cols() * n);
  for (Eigen::Index c = 0; c < in.cols(); ++c) out.middleCols(c * n, n) = in.col(c).replicate(1, n);
}

}  // namespace hipode::nn
