// Payload digests: XXH3-64 of a batch's content, seeded by its seq, so a
// reader can prove bit-exact delivery batch by batch and for a whole stream.
#pragma once

#include <cstdint>

#include "bus/messages.hpp"

namespace hipode::bus {

// Covers seq, first_index, origin, dimensions, count and every array; not the
// header fields that change on retransmission.
uint64_t payload_digest(const msg::TransitionBatch& batch);

}  // namespace hipode::bus
