// What hipode-dashboard knows of a running pipeline: every component's status, every stream's
// accounting and every learner's scores, kept from the bus messages (idl/hipode.idl) and read as
// one JSON snapshot by the page. A model only: DashboardBus (bus_watch.hpp) feeds it, tests feed it
// messages directly, the HTTP server serves its snapshot.
//
// The bus is not trusted: a foreign participant on the domain can send any strings and numbers.
// So every text is cut to a length and made valid UTF-8, non-finite numbers become null, and the
// counts of components, streams, writers, readers, learners and points are capped (what was
// dropped is counted in the snapshot, never silently). The page shows texts as text, not HTML.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bus/messages.hpp"

namespace hipode::dashboard {

struct ViewLimits {
  size_t components = 256;
  size_t streams = 32;
  size_t writers_per_stream = 128;
  size_t readers_per_stream = 512;   // (reader, writer) pairs
  size_t learners = 64;
  size_t points_per_learner = 1000;  // beyond: every second point of the older half is dropped
  size_t metrics_per_component = 32;
  size_t text = 300;                 // bytes of a name, a detail, a reason
};

// Counts per second from successive samples of a counter, over the last few seconds.
class Rate {
 public:
  void add(double t, double value);
  std::optional<double> per_second() const;

 private:
  std::deque<std::pair<double, double>> samples_;  // (t, value), oldest first
};

class PipelineView {
 public:
  explicit PipelineView(ViewLimits limits = {});

  // t: seconds since the dashboard started (its clock, not the sender's).
  void on_status(const msg::ComponentStatus& s, double t);
  void on_report(const msg::LearnerReport& r, double t);
  void on_heartbeat(const msg::Heartbeat& h, double t);
  void on_feedback(const msg::ReaderFeedback& f, double t);
  void on_end(const msg::EndOfStream& e, double t);
  void on_description(const msg::DatasetDescription& d, double t);
  // A problem of the dashboard itself (a stream it cannot watch), shown on the page.
  void note(const std::string& text);

  // Streams named so far (by the command line, statuses' reads/writes, any stream message).
  std::vector<std::string> stream_names() const;
  void add_stream(const std::string& name);

  uint64_t version() const { return version_; }  // increases on every change
  // The whole state; `header` (title, bus, mode) is merged in at the top.
  nlohmann::json snapshot(double t, const nlohmann::json& header = {}) const;

 private:
  struct Component {
    msg::ComponentStatus status;
    double first_heard = 0, last_heard = 0;
    Rate in_rate, out_rate;
  };
  struct Writer {
    msg::Heartbeat beat;
    std::optional<msg::EndOfStream> end;
    double last_heard = 0;
    Rate rate;
  };
  struct Reader {
    std::string name;
    uint64_t batches_received = 0, batches_rejected = 0, batches_repaired = 0, missing = 0;
    bool complete = false;
    double last_heard = 0;
  };
  struct Stream {
    std::optional<msg::DatasetDescription> description;
    std::map<uint64_t, Writer> writers;                         // by writer_id
    std::map<std::pair<uint64_t, uint64_t>, Reader> readers;    // by (reader_id, writer_id)
  };
  struct Point {
    double step, score, return_mean;
    double real_seen, synthetic_seen;
  };
  struct Learner {
    msg::LearnerReport last;
    std::vector<Point> points;
    double last_heard = 0;
  };

  Stream* stream(const std::string& name);  // nullptr past the cap (counted)
  std::string clean(const std::string& text) const;

  ViewLimits limits_;
  std::map<std::string, Component> components_;
  std::map<std::string, Stream> streams_;
  std::map<std::string, Learner> learners_;
  std::vector<std::string> notes_;
  std::map<std::string, uint64_t> dropped_;  // what a cap turned away, by kind
  uint64_t version_ = 0;
};

}  // namespace hipode::dashboard
