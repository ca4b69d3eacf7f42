// The reset seed of evaluation episode `episode` of a run seeded `run_seed`: every evaluation of
// a run starts from the same states, so its returns are comparable along training. Header-only,
// so a learner outside C++ (the Python door, common/python) evaluates from the same states as
// hipode-learn.
#pragma once

#include <cstdint>

#include "nn/rng.hpp"

namespace hipode::nn {

inline constexpr std::uint64_t kEvaluationSeedStream = 0x3C6EF372FE94F82BULL;

inline std::uint64_t evaluation_seed(std::uint64_t run_seed, std::int64_t episode) {
  return mix_seed(run_seed, kEvaluationSeedStream, episode);
}

}  // namespace hipode::nn
