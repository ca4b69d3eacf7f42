// hipode-learn's own check on the batches a StreamReader accepted: every stream must carry the
// real stream's dimensions, which a synthetic stream's reader cannot know by itself (its own
// description may well agree with its wrong batches). A rejected batch is counted against its
// stream and writer, named in the log, and moved from accepted to rejected in the stream's report.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "bus/messages.hpp"
#include "bus/stream.hpp"

namespace hipode::learn {

class DimsCheck {
 public:
  explicit DimsCheck(std::vector<std::string> streams) : streams_(std::move(streams)), rejected_(streams_.size()) {}

  // True if batch (of streams[stream]) has obs_dim x action_dim; else counts it, logs and keeps
  // "stream 'S' writer 'W' batch N rejected: dims obs 5 / action 3, the real stream's are 11 / 3".
  bool admit(std::size_t stream, const msg::TransitionBatch& batch, uint32_t obs_dim, uint32_t action_dim);
  // `report` of streams[stream] with this check's rejections applied.
  bus::StreamReport adjust(std::size_t stream, bus::StreamReport report) const;
  uint64_t rejected_batches(std::size_t stream) const { return rejected_[stream].batches; }

 private:
  struct Rejected {
    uint64_t batches = 0, transitions = 0;
    std::map<uint64_t, std::pair<uint64_t, uint64_t>> by_writer;  // writer_id -> (batches, transitions)
    std::vector<std::string> errors;
  };
  std::vector<std::string> streams_;
  std::vector<Rejected> rejected_;
};

}  // namespace hipode::learn
