// A deterministic test pattern of transitions: transition i of seed s has
// the same bits everywhere, so a reader can check bit-exact delivery without
// the data. Values are finite floats with arbitrary sign, mantissa and small
// exponents (denormals and -0 included); flags and ids follow i.
// Used by hipode-send-pattern / hipode-verify-stream, the tests and benchmarks.
#pragma once

#include <cstdint>

#include "bus/messages.hpp"

namespace hipode::bus {

// Fills `batch` with transitions first .. first+count-1 of the pattern.
void fill_pattern(msg::TransitionBatch& batch, uint64_t seed, uint64_t first, uint32_t count, uint32_t obs_dim,
                  uint32_t action_dim);

// "" if the batch's arrays hold exactly the pattern for its first_index and
// count, else the first differing array and index.
std::string check_pattern(const msg::TransitionBatch& batch, uint64_t seed);

}  // namespace hipode::bus
