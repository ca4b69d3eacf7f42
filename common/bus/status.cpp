#include "bus/status.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <thread>

#include "bus/stream.hpp"

namespace hipode::bus {

uint32_t readers_from_environment(const char* variable) {
  const char* v = std::getenv(variable);
  if (!v || !*v) return 0;
  char* end = nullptr;
  const unsigned long n = std::strtoul(v, &end, 10);
  return end && *end == '\0' && n < 1024 ? uint32_t(n) : 0;
}

StatusPublisher::StatusPublisher(Participant& participant, std::string component_name, std::string role)
    : expected_readers(readers_from_environment("HIPODE_STATUS_READERS")),
      writer_(participant.writer<msg::ComponentStatus>(kStatusTopic, "status")) {
  last_.component_name = std::move(component_name);
  last_.role = std::move(role);
  last_.vendor = to_string(participant.vendor());
  last_.pid = static_cast<int32_t>(::getpid());
  update(msg::ComponentState::Starting, "starting", 0, 0, true);
}

void StatusPublisher::set_metric(const std::string& name, double value) {
  for (size_t i = 0; i < last_.metric_names.size(); ++i)
    if (last_.metric_names[i] == name) {
      last_.metric_values[i] = value;
      return;
    }
  last_.metric_names.push_back(name);
  last_.metric_values.push_back(value);
}

void StatusPublisher::update(msg::ComponentState state, const std::string& detail, uint64_t items_in,
                             uint64_t items_out, bool force) {
  const uint64_t now = steady_ns();
  const bool changed = state != last_.state;
  last_.state = state;
  last_.detail = detail;
  last_.items_in = items_in;
  last_.items_out = items_out;
  last_.time_ns = now;
  if (!force && !changed && last_sent_ns_ && now - last_sent_ns_ < uint64_t(min_period_ms) * 1000000ull) return;
  const uint32_t matched = writer_.matched_readers();
  writer_.write(last_);
  last_sent_ns_ = now;
  // A final word is often the last thing a process writes before it exits: make sure the
  // readers (the launcher, the dashboard) have it before the participant goes away.
  if (state == msg::ComponentState::Done || state == msg::ComponentState::Failed)
    deliver_last_word(writer_, last_, matched, expected_readers, std::chrono::milliseconds(final_match_timeout_ms),
                      std::chrono::milliseconds(final_ack_timeout_ms));
}

}  // namespace hipode::bus
