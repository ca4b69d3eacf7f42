#pragma once
// Double random numbers for tasks (reset noise, random actions) with their own uniform/normal
// transforms over the project's one generator (random/xoshiro256.hpp), so trajectories are
// bit-identical for a seed whatever the standard library (std:: distributions are not portable).

#include <cstdint>

#include "random/xoshiro256.hpp"

namespace hipode::tasks {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) { reseed(seed); }

  void reseed(std::uint64_t seed) {
    core_.reseed(seed);
    has_spare_normal_ = false;
  }

  std::uint64_t next_u64() { return core_.next_u64(); }

  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform in [low, high).
  double uniform(double low, double high) { return low + (high - low) * uniform(); }
  // Standard normal (Box-Muller; the second value is kept for the next call).
  double normal();

 private:
  random::Xoshiro256 core_;
  double spare_normal_ = 0.0;
  bool has_spare_normal_ = false;
};

}  // namespace hipode::tasks
