#include "dashboard/bus_watch.hpp"

#include "bus/status.hpp"
#include "bus/stream.hpp"

namespace hipode::dashboard {

bool is_stream_name(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (const char c : name)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-')) return false;
  return true;
}

BusWatch::BusWatch(bus::Participant& participant, PipelineView& view)
    : participant_(participant),
      view_(view),
      status_(participant.reader<msg::ComponentStatus>(bus::kStatusTopic, "status")),
      reports_(participant.reader<msg::LearnerReport>(bus::kLearnerReportTopic, "status")) {}

void BusWatch::watch(const std::string& stream) {
  if (streams_.count(stream) || refused_.count(stream)) return;
  if (!is_stream_name(stream)) {
    refused_.insert(stream);
    view_.note("not watching stream '" + stream + "': a stream name is 1-64 letters, digits, '_' or '-'");
    return;
  }
  const bus::StreamTopics topics = bus::StreamTopics::of(stream);
  try {
    StreamReaders r;
    r.heartbeat = participant_.reader<msg::Heartbeat>(topics.heartbeat, "heartbeat");
    r.feedback = participant_.reader<msg::ReaderFeedback>(topics.feedback, "stream_feedback");
    r.end = participant_.reader<msg::EndOfStream>(topics.end, "stream_control");
    r.description = participant_.reader<msg::DatasetDescription>(topics.description, "stream_control");
    streams_.emplace(stream, std::move(r));
  } catch (const bus::BusError& e) {
    refused_.insert(stream);
    view_.note("cannot watch stream '" + stream + "': " + e.what());
  }
}

void BusWatch::poll(double t) {
  statuses_buf_.clear();
  status_.take(statuses_buf_, 4096);
  for (const auto& s : statuses_buf_) view_.on_status(s, t);
  reports_buf_.clear();
  reports_.take(reports_buf_, 4096);
  for (const auto& r : reports_buf_) view_.on_report(r, t);
  for (auto& [name, r] : streams_) {
    descriptions_buf_.clear();
    r.description.take(descriptions_buf_, 256);
    for (const auto& d : descriptions_buf_)
      if (d.stream == name) view_.on_description(d, t);
    beats_buf_.clear();
    r.heartbeat.take(beats_buf_, 4096);
    for (const auto& b : beats_buf_)
      if (b.stream == name) view_.on_heartbeat(b, t);
    feedback_buf_.clear();
    r.feedback.take(feedback_buf_, 4096);
    for (const auto& f : feedback_buf_)
      if (f.stream == name) view_.on_feedback(f, t);
    ends_buf_.clear();
    r.end.take(ends_buf_, 4096);
    for (const auto& e : ends_buf_)
      if (e.stream == name) view_.on_end(e, t);
  }
  for (const auto& name : view_.stream_names()) watch(name);
}

}  // namespace hipode::dashboard
