// Checks a received batch against what the reader expects. Rejections are
// counted and reported by StreamReader; the reader keeps running.
#pragma once

#include <cstdint>
#include <string>

#include "bus/messages.hpp"

namespace hipode::bus {

struct BatchExpectation {
  std::string stream;          // batches of another stream are foreign
  uint32_t obs_dim = 0;        // 0: not checked
  uint32_t action_dim = 0;     // 0: not checked
  bool check_digest = true;
  bool check_finite = true;    // NaN or Inf anywhere in obs/actions/rewards/next_obs
};

// "" if the batch is acceptable, else what is wrong and where (array, index).
std::string validate_batch(const msg::TransitionBatch& batch, const BatchExpectation& expect);

}  // namespace hipode::bus
