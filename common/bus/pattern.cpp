#include "bus/pattern.hpp"

#include <cstring>
#include <string>

namespace hipode::bus {
namespace {

inline uint64_t mix(uint64_t x) {  // splitmix64 finalizer
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

inline float value(uint64_t seed, uint64_t index, uint32_t field, uint32_t component) {
  const uint64_t h = mix(seed ^ mix(index * 0x100000001b3ull + (uint64_t{field} << 32) + component));
  uint32_t bits = static_cast<uint32_t>(h) & ~(1u << 30);  // exponent < 128: never NaN or Inf
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

enum Field : uint32_t { kObs = 1, kAction = 2, kReward = 3, kNextObs = 4 };

}  // namespace

void fill_pattern(msg::TransitionBatch& b, uint64_t seed, uint64_t first, uint32_t count, uint32_t obs_dim,
                  uint32_t action_dim) {
  b.resize(count, obs_dim, action_dim);
  b.first_index = first;
  for (uint32_t t = 0; t < count; ++t) {
    const uint64_t i = first + t;
    for (uint32_t k = 0; k < obs_dim; ++k) {
      b.obs[size_t{t} * obs_dim + k] = value(seed, i, kObs, k);
      b.next_obs[size_t{t} * obs_dim + k] = value(seed, i, kNextObs, k);
    }
    for (uint32_t k = 0; k < action_dim; ++k) b.actions[size_t{t} * action_dim + k] = value(seed, i, kAction, k);
    b.rewards[t] = value(seed, i, kReward, 0);
    b.terminals[t] = (i % 997) == 996;
    b.timeouts[t] = (i % 1000) == 999;
    b.episode_ids[t] = static_cast<int64_t>(i / 1000);
    b.step_ids[t] = static_cast<int32_t>(i % 1000);
  }
}

std::string check_pattern(const msg::TransitionBatch& b, uint64_t seed) {
  msg::TransitionBatch expected;
  fill_pattern(expected, seed, b.first_index, b.count, b.obs_dim, b.action_dim);
  auto differs = [](const auto& x, const auto& y) {
    return x.size() != y.size() || (!x.empty() && std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) != 0);
  };
  const std::string where = " differs from the pattern (batch of transitions " + std::to_string(b.first_index) +
                            ".." + std::to_string(b.first_index + b.count) + ")";
  if (differs(b.obs, expected.obs)) return "obs" + where;
  if (differs(b.actions, expected.actions)) return "actions" + where;
  if (differs(b.rewards, expected.rewards)) return "rewards" + where;
  if (differs(b.next_obs, expected.next_obs)) return "next_obs" + where;
  if (differs(b.terminals, expected.terminals)) return "terminals" + where;
  if (differs(b.timeouts, expected.timeouts)) return "timeouts" + where;
  if (differs(b.episode_ids, expected.episode_ids)) return "episode_ids" + where;
  if (differs(b.step_ids, expected.step_ids)) return "step_ids" + where;
  return "";
}

}  // namespace hipode::bus
