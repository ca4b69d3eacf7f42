// hipode-dashboard's ears: the readers of hipode/status, hipode/learner_report and, for every
// stream it learns of, the stream's heartbeat, feedback, end and description topics. It only
// reads (it is neither a writer nor a reader of any stream's data, so no stream waits for it).
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

#include "bus/bus.hpp"
#include "dashboard/pipeline_view.hpp"

namespace hipode::dashboard {

class BusWatch {
 public:
  BusWatch(bus::Participant& participant, PipelineView& view);
  // Takes what arrived into the view (t: the dashboard's seconds), then starts watching the
  // streams the view learnt of since the last call.
  void poll(double t);

 private:
  struct StreamReaders {
    bus::Reader<msg::Heartbeat> heartbeat;
    bus::Reader<msg::ReaderFeedback> feedback;
    bus::Reader<msg::EndOfStream> end;
    bus::Reader<msg::DatasetDescription> description;
  };
  void watch(const std::string& stream);

  bus::Participant& participant_;
  PipelineView& view_;
  bus::Reader<msg::ComponentStatus> status_;
  bus::Reader<msg::LearnerReport> reports_;
  std::map<std::string, StreamReaders> streams_;
  std::set<std::string> refused_;  // names that are no topic name; said once
  std::vector<msg::ComponentStatus> statuses_buf_;
  std::vector<msg::LearnerReport> reports_buf_;
  std::vector<msg::Heartbeat> beats_buf_;
  std::vector<msg::ReaderFeedback> feedback_buf_;
  std::vector<msg::EndOfStream> ends_buf_;
  std::vector<msg::DatasetDescription> descriptions_buf_;
};

// A stream name hipode-dashboard subscribes to: letters, digits, '_' and '-', 1..64 of them.
bool is_stream_name(const std::string& name);

}  // namespace hipode::dashboard
