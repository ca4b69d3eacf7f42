// hipode-learn's file input: the real data and any synthetic data from D4RL-format HDF5 files
// instead of the bus (the experiment's learners read the synthetic files made once per
// condition). Rows go through the same TransitionBatch path a producer publishes them by, and
// the description is the one hipode-produce would publish for the file, so a learner on files
// and one on the file's stream start from the same replay and normalizer.
#pragma once

#include <string>
#include <vector>

#include "bus/messages.hpp"
#include "learn/mixed_replay.hpp"

namespace hipode::learn {

struct FileReplay {
  MixedReplay replay;
  msg::DatasetDescription description;  // of the real file, as stream `real_stream`; task from its metadata
};

// Throws data::DatasetError / std::runtime_error naming the file (unreadable, NaN, a synthetic
// file whose dims differ from the real file's). The replay is in canonical order.
FileReplay load_replay_files(const std::string& real_file, const std::vector<std::string>& synthetic_files,
                             double synthetic_share, const std::string& real_stream);

// round(amount * real transitions): the synthetic rows a run keeps (see MixedReplay::limit_synthetic).
std::size_t synthetic_limit(double amount, std::size_t real_transitions);

}  // namespace hipode::learn
