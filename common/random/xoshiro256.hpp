// The project's one pseudo-random generator: xoshiro256** (Blackman and Vigna), its state seeded
// through splitmix64. Our own, not std::mt19937 with std:: distributions, because those differ
// between standard libraries and a seed must give the same run everywhere. The libraries that
// draw numbers (nn/rng.hpp: float weights and noise; tasks/rng.hpp: double resets and actions) put
// their own transforms on top of this one stream.
#pragma once

#include <cstdint>

namespace hipode::random {

class Xoshiro256 {
 public:
  explicit Xoshiro256(std::uint64_t seed = 0) { reseed(seed); }

  void reseed(std::uint64_t seed) {
    for (auto& word : state_) word = splitmix64(seed);
  }

  std::uint64_t next_u64() {
    const std::uint64_t result = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }

  // The four state words, for checkpoints that resume bit for bit.
  const std::uint64_t* words() const { return state_; }
  void set_words(const std::uint64_t words[4]) {
    for (int i = 0; i < 4; ++i) state_[i] = words[i];
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  // Advances `x` (the seed) and returns the next seeding word.
  static std::uint64_t splitmix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }

  std::uint64_t state_[4]{};
};

}  // namespace hipode::random
