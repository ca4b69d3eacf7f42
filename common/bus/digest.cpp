#include "bus/digest.hpp"

#include <xxhash.h>

namespace hipode::bus {
namespace {

template <class T>
void update(XXH3_state_t* state, const std::vector<T>& values) {
  const uint64_t size = values.size();
  XXH3_64bits_update(state, &size, sizeof(size));
  if (!values.empty()) XXH3_64bits_update(state, values.data(), values.size() * sizeof(T));
}

}  // namespace

uint64_t payload_digest(const msg::TransitionBatch& b) {
  XXH3_state_t* state = XXH3_createState();
  XXH3_64bits_reset_withSeed(state, b.seq);
  const uint64_t header[] = {b.first_index, static_cast<uint64_t>(b.origin), b.obs_dim, b.action_dim, b.count};
  XXH3_64bits_update(state, header, sizeof(header));
  XXH3_64bits_update(state, b.generator_id.data(), b.generator_id.size());
  update(state, b.obs);
  update(state, b.actions);
  update(state, b.rewards);
  update(state, b.next_obs);
  update(state, b.terminals);
  update(state, b.timeouts);
  update(state, b.episode_ids);
  update(state, b.step_ids);
  const uint64_t digest = XXH3_64bits_digest(state);
  XXH3_freeState(state);
  return digest;
}

}  // namespace hipode::bus
