// Pipeline status on the bus: every stage announces itself and its progress on
// hipode/status (ComponentStatus, latest per component_name), learners their
// evaluations on hipode/learner_report (LearnerReport, latest per learner).
// The launcher and people (hipode-verify-stream's peers) read these topics;
// profile "status" is reliable + transient-local, so a late reader sees the latest.
#pragma once

#include <chrono>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "bus/bus.hpp"
#include "bus/messages.hpp"

namespace hipode::bus {

inline constexpr const char* kStatusTopic = "hipode/status";
inline constexpr const char* kLearnerReportTopic = "hipode/learner_report";

// Delivers the last sample a process writes on one of these topics before it exits: waits up to
// `match_timeout` for `expected_readers` to match, writes the sample again if readers matched
// after it was written (`matched_when_written`), then waits up to `ack_timeout` for every matched
// reader's acknowledgment. Written again because transient-local history did not reach a Fast DDS
// reader matched late to a Cyclone writer before the writer exited, though the writer's wait for
// acknowledgments had returned (tests/pipeline/learn_test.cpp, LearnReports); a live sample does.
// Another reader taking a lost one's place within the wait is not noticed (counts only).
template <class T>
void deliver_last_word(Writer<T>& writer, const T& sample, uint32_t matched_when_written, uint32_t expected_readers,
                       std::chrono::milliseconds match_timeout, std::chrono::milliseconds ack_timeout) {
  const auto deadline = std::chrono::steady_clock::now() + match_timeout;
  while (writer.matched_readers() < expected_readers && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (writer.matched_readers() > matched_when_written) writer.write(sample);
  writer.wait_for_acknowledgments(ack_timeout);
}

class StatusPublisher {
 public:
  // role: producer, augmenter, consumer or tool.
  StatusPublisher(Participant& participant, std::string component_name, std::string role);
  // Publishes the status (rate-limited to one per `min_period_ms` unless the state changes
  // or force is set, so callers may call it from a hot loop).
  void update(msg::ComponentState state, const std::string& detail, uint64_t items_in, uint64_t items_out,
              bool force = false);
  void running(const std::string& detail, uint64_t items_in, uint64_t items_out) {
    update(msg::ComponentState::Running, detail, items_in, items_out);
  }
  void done(const std::string& detail, uint64_t items_in, uint64_t items_out) {
    update(msg::ComponentState::Done, detail, items_in, items_out, true);
  }
  void failed(const std::string& detail) { update(msg::ComponentState::Failed, detail, last_.items_in, last_.items_out, true); }
  // One of the stage's own figures (e.g. "accepted"), sent with every status from the next update
  // on; a live view (hipode-dashboard) draws them.
  void set_metric(const std::string& name, double value);
  // The streams it reads and writes (the edges of the pipeline's graph in a live view).
  void set_streams(std::vector<std::string> reads, std::vector<std::string> writes) {
    last_.reads = std::move(reads);
    last_.writes = std::move(writes);
  }
  const msg::ComponentStatus& last() const { return last_; }
  int min_period_ms = 250;
  int final_ack_timeout_ms = 2000;  // Done/Failed wait this long for readers' acknowledgments
  // How many status readers the pipeline has (hipode-launch sets HIPODE_STATUS_READERS: its
  // launchers and the dashboard it started), and how long a final word waits for that many to
  // match before it waits for their acknowledgments. A stage that ends within its first second
  // would otherwise be gone before a reader of the other vendor had discovered it (a 0.5 s
  // producer under load: the dashboard never heard of it).
  uint32_t expected_readers = 0;
  int final_match_timeout_ms = 5000;

 private:
  Writer<msg::ComponentStatus> writer_;
  msg::ComponentStatus last_;
  uint64_t last_sent_ns_ = 0;
};

// How many readers of a topic a pipeline says it has, from an environment variable hipode-launch
// sets for every stage (HIPODE_STATUS_READERS, HIPODE_REPORT_READERS); 0 if it is unset or not a
// whole number below 1024.
uint32_t readers_from_environment(const char* variable);

}  // namespace hipode::bus
