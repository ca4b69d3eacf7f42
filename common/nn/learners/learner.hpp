// The small interface every offline learner implements, and the helpers they share.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "nn/adam.hpp"
#include "nn/checkpoint.hpp"
#include "nn/learners/replay.hpp"
#include "nn/params.hpp"

namespace hipode::nn {

// Scalar training diagnostics of one step, by name (CORL's log_dict). Names are string literals
// and the list is a fixed array kept in name order (the order std::map gave, so metrics.jsonl and
// the LearnerReport read as before): a training step allocates nothing for its metrics.
class Metrics {
 public:
  struct Entry {
    const char* name;
    double value;
  };
  static constexpr int kCapacity = 16;

  // The value named `name` (a string literal), added as 0 if absent.
  double& operator[](const char* name) {
    int i = 0;
    while (i < size_ && std::strcmp(entries_[i].name, name) < 0) ++i;
    if (i < size_ && std::strcmp(entries_[i].name, name) == 0) return entries_[i].value;
    if (size_ == kCapacity) throw std::length_error("Metrics: more than 16 metrics in one step");
    for (int j = size_; j > i; --j) entries_[j] = entries_[j - 1];
    ++size_;
    entries_[i] = {name, 0.0};
    return entries_[i].value;
  }
  // The value named `name`, or `absent` if the step did not set it.
  double value_or(std::string_view name, double absent) const {
    for (int i = 0; i < size_; ++i)
      if (name == entries_[i].name) return entries_[i].value;
    return absent;
  }
  const Entry* begin() const { return entries_.data(); }
  const Entry* end() const { return entries_.data() + size_; }
  int size() const { return size_; }
  bool empty() const { return size_ == 0; }
  // The same names with the same values (bit-exact resume compares two steps' metrics).
  friend bool operator==(const Metrics& a, const Metrics& b) {
    if (a.size_ != b.size_) return false;
    for (int i = 0; i < a.size_; ++i)
      if (std::strcmp(a.entries_[i].name, b.entries_[i].name) != 0 || a.entries_[i].value != b.entries_[i].value)
        return false;
    return true;
  }

 private:
  std::array<Entry, kCapacity> entries_{};
  int size_ = 0;
};

// Weights, gradients and optimizer of one trained network.
struct TrainedNet {
  Parameters params;
  Adam adam;

  TrainedNet() = default;
  TrainedNet(const ParamLayout& layout, const AdamConfig& adam_config)
      : params(layout), adam(adam_config, layout) {}
  void save(CheckpointWriter& writer, const std::string& name) const {
    writer.add_parameters(name, params);
    writer.add_adam(name, params.layout(), adam);
  }
  void load(const CheckpointReader& reader, const std::string& name) {
    reader.read_parameters(name, params);
    reader.read_adam(name, params.layout(), adam);
  }
};

// Generator state as six int64 records "<name>.0" .. "<name>.5", so a resumed run draws
// the same noise as an uninterrupted one.
inline void save_rng(CheckpointWriter& writer, const std::string& name, const Rng& rng) {
  const Rng::State s = rng.state();
  for (int i = 0; i < 4; ++i) writer.add_int(name + "." + std::to_string(i), static_cast<std::int64_t>(s.words[i]));
  std::uint32_t spare_bits;
  std::memcpy(&spare_bits, &s.spare_normal, sizeof(spare_bits));
  writer.add_int(name + ".4", s.has_spare_normal ? 1 : 0);
  writer.add_int(name + ".5", spare_bits);
}
inline void load_rng(const CheckpointReader& reader, const std::string& name, Rng& rng) {
  Rng::State s{};
  for (int i = 0; i < 4; ++i) s.words[i] = static_cast<std::uint64_t>(reader.read_int(name + "." + std::to_string(i)));
  s.has_spare_normal = reader.read_int(name + ".4") != 0;
  const auto spare_bits = static_cast<std::uint32_t>(reader.read_int(name + ".5"));
  std::memcpy(&s.spare_normal, &spare_bits, sizeof(spare_bits));
  rng.set_state(s);
}

// One record of a learner's training state: its name and the field it is saved from and loaded into.
struct StateRecord {
  std::string name;
  std::variant<std::int64_t*, Rng*, StateNormalizer*, TrainedNet*, Parameters*> field;
};

class Learner {
 public:
  virtual ~Learner() = default;
  virtual const char* name() const = 0;
  // One gradient step on a batch sampled with sample_batch(..., normalizer(), ...).
  virtual Metrics train_step(const Batch& batch) = 0;
  // Evaluation action for RAW (unnormalized) observations, obs (obs_dim x B) -> (act_dim x B).
  virtual void act(ConstMatrixRef raw_obs, Matrix& actions) = 0;
  virtual const StateNormalizer& normalizer() const = 0;
  // Every record of the training state (step count, RNG, normalizer, networks with their Adam
  // moments, target networks), by name, in checkpoint order: listed once, so that what save_to
  // writes and what load_from reads cannot disagree.
  virtual std::vector<StateRecord> training_state() = 0;
  // Those records, names prefixed, so a learner can sit inside a larger checkpoint (hipode-learn's,
  // the online trainer's).
  void save_to(CheckpointWriter& writer, const std::string& prefix) const;
  void load_from(const CheckpointReader& reader, const std::string& prefix);
  // The same records alone in a file (prefix "").
  void save(const std::string& path) const {
    CheckpointWriter writer;
    save_to(writer, "");
    writer.write(path);
  }
  void load(const std::string& path) { load_from(CheckpointReader(path), ""); }
};

inline void Learner::save_to(CheckpointWriter& writer, const std::string& prefix) const {
  // The records point into this learner for load_from's sake; saving only reads through them.
  for (const StateRecord& r : const_cast<Learner*>(this)->training_state()) {
    const std::string name = prefix + r.name;
    if (auto* v = std::get_if<std::int64_t*>(&r.field)) writer.add_int(name, **v);
    else if (auto* rng = std::get_if<Rng*>(&r.field)) save_rng(writer, name, **rng);
    else if (auto* n = std::get_if<StateNormalizer*>(&r.field)) (*n)->save(writer, name);
    else if (auto* net = std::get_if<TrainedNet*>(&r.field)) (*net)->save(writer, name);
    else writer.add_parameters(name, *std::get<Parameters*>(r.field));
  }
}

inline void Learner::load_from(const CheckpointReader& reader, const std::string& prefix) {
  for (const StateRecord& r : training_state()) {
    const std::string name = prefix + r.name;
    if (auto* v = std::get_if<std::int64_t*>(&r.field)) **v = reader.read_int(name);
    else if (auto* rng = std::get_if<Rng*>(&r.field)) load_rng(reader, name, **rng);
    else if (auto* n = std::get_if<StateNormalizer*>(&r.field)) (*n)->load(reader, name);
    else if (auto* net = std::get_if<TrainedNet*>(&r.field)) (*net)->load(reader, name);
    else reader.read_parameters(name, *std::get<Parameters*>(r.field));
  }
}

// min(Q1, Q2) elementwise: out (1 x B) from q1, q2 (1 x B).
inline void twin_min(RowVector& out, const Matrix& q1, const Matrix& q2) { out = q1.cwiseMin(q2); }

}  // namespace hipode::nn
