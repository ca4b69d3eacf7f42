// Deterministic float random numbers for networks: weights, noise, minibatch indices, drawn
// from the project's one generator (random/xoshiro256.hpp) so a seed reproduces a run bit for bit.
#pragma once

#include <cmath>
#include <cstdint>

#include "nn/tensor.hpp"
#include "random/xoshiro256.hpp"

namespace hipode::nn {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) { reseed(seed); }

  void reseed(std::uint64_t seed) {
    core_.reseed(seed);
    has_spare_normal_ = false;
  }

  std::uint64_t next_u64() { return core_.next_u64(); }

  // Uniform in [0, 1) with 24 random bits (every float in the grid is exact).
  float uniform() { return static_cast<float>(next_u64() >> 40) * 0x1.0p-24f; }
  float uniform(float low, float high) { return low + (high - low) * uniform(); }

  // Uniform integer in [0, n) (Lemire's multiply-shift; bias < n / 2^64).
  std::uint64_t below(std::uint64_t n) {
    return static_cast<std::uint64_t>((static_cast<unsigned __int128>(next_u64()) * n) >> 64);
  }

  // Standard normal by Box-Muller in double, one spare kept.
  float normal() {
    if (has_spare_normal_) {
      has_spare_normal_ = false;
      return spare_normal_;
    }
    double u1 = (static_cast<double>(next_u64() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
    double u2 = static_cast<double>(next_u64() >> 11) * 0x1.0p-53;
    double radius = std::sqrt(-2.0 * std::log(u1));
    double angle = 2.0 * M_PI * u2;
    spare_normal_ = static_cast<float>(radius * std::sin(angle));
    has_spare_normal_ = true;
    return static_cast<float>(radius * std::cos(angle));
  }

  // Full generator state (for bit-exact resume from checkpoints).
  struct State {
    std::uint64_t words[4];
    bool has_spare_normal;
    float spare_normal;
  };
  State state() const {
    const std::uint64_t* w = core_.words();
    return {{w[0], w[1], w[2], w[3]}, has_spare_normal_, spare_normal_};
  }
  void set_state(const State& s) {
    core_.set_words(s.words);
    has_spare_normal_ = s.has_spare_normal;
    spare_normal_ = s.spare_normal;
  }

  void fill_normal(MatrixRef m) {
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      for (Eigen::Index r = 0; r < m.rows(); ++r) m(r, c) = normal();
  }
  void fill_uniform(MatrixRef m, float low, float high) {
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      for (Eigen::Index r = 0; r < m.rows(); ++r) m(r, c) = uniform(low, high);
  }

 private:
  random::Xoshiro256 core_;
  bool has_spare_normal_ = false;
  float spare_normal_ = 0.0f;
};

// The seed of item `index` of a named stream (`stream`: a fixed constant per use) of a run seeded
// `seed`: episodes' reset seeds, evaluation seeds. Two draws keep neighbouring indices unrelated.
inline std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t stream, std::int64_t index) {
  Rng rng(seed ^ stream);
  const std::uint64_t base = rng.next_u64();
  Rng indexed(base + static_cast<std::uint64_t>(index));
  return indexed.next_u64();
}

}  // namespace hipode::nn
