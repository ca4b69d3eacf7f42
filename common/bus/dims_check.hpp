// A consumer's own check on the batches its StreamReaders accepted: every stream must carry the
// dimensions of a reference (hipode-learn: the real stream's; hipode-record: the file's), which
// one stream's reader cannot know by itself (its own description may well agree with its wrong
// batches). A rejected batch is counted against its stream and writer, named with its seq in the
// log, and moved from accepted to rejected in the stream's report.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "bus/messages.hpp"
#include "bus/stream.hpp"

namespace hipode::bus {

class DimsCheck {
 public:
  // `reference` names whose dims they must have, in the messages ("the real stream's").
  explicit DimsCheck(std::vector<std::string> streams, std::string reference = "the real stream's")
      : streams_(std::move(streams)), reference_(std::move(reference)), rejected_(streams_.size()) {}

  // True if batch (of streams[stream]) has obs_dim x action_dim; else counts it, logs and keeps
  // "stream 'S' writer 'W' (id) batch N rejected: dims obs 5 / action 3, the real stream's are 11 / 3".
  bool admit(std::size_t stream, const msg::TransitionBatch& batch, uint32_t obs_dim, uint32_t action_dim);
  // `report` of streams[stream] with this check's rejections applied.
  StreamReport adjust(std::size_t stream, StreamReport report) const;
  uint64_t rejected_batches(std::size_t stream) const { return rejected_[stream].batches; }

 private:
  struct Rejected {
    uint64_t batches = 0, transitions = 0;
    std::map<uint64_t, std::pair<uint64_t, uint64_t>> by_writer;  // writer_id -> (batches, transitions)
    std::vector<std::string> errors;
  };
  std::vector<std::string> streams_;
  std::string reference_;
  std::vector<Rejected> rejected_;
};

}  // namespace hipode::bus
