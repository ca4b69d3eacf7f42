// hipode-dashboard's two untrusted inputs: what a foreign participant sends on the bus (messages
// made from the bytes, fed to dashboard::PipelineView) and the JSON files of a run folder
// (dashboard::load_run_folder on the bytes as a summary.json and as a learner record).
// Oracle: no crash or UB; the snapshot is valid UTF-8 (a strict dump never throws), within the
// view's limits; a folder is an error only as std::runtime_error.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "dashboard/pipeline_view.hpp"
#include "dashboard/run_folder.hpp"
#include "fuzz_input_file.hpp"

namespace {

// Takes bytes off the front of the input, zeros once it is used up.
struct Bytes {
  const uint8_t* data;
  size_t size;
  uint8_t byte() { return size ? (--size, *data++) : 0; }
  uint64_t number() {
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v = (v << 8) | byte();
    return v;
  }
  double real() {
    const uint64_t bits = number();
    double d;
    static_assert(sizeof d == sizeof bits);
    __builtin_memcpy(&d, &bits, sizeof d);
    return d;
  }
  std::string text() {
    const size_t n = std::min<size_t>(byte() * 4u, size);
    std::string s(reinterpret_cast<const char*>(data), n);
    data += n, size -= n;
    return s;
  }
};

void feed_the_view(const uint8_t* data, size_t size) {
  hipode::dashboard::ViewLimits limits;
  limits.components = 8;
  limits.streams = 4;
  limits.writers_per_stream = 4;
  limits.readers_per_stream = 4;
  limits.learners = 4;
  limits.points_per_learner = 16;
  limits.text = 24;
  hipode::dashboard::PipelineView view(limits);
  Bytes in{data, size};
  double t = 0;
  while (in.size) {
    t += double(in.byte()) / 16;
    switch (in.byte() % 6) {
      case 0: {
        hipode::msg::ComponentStatus s;
        s.component_name = in.text();
        s.role = in.text();
        s.detail = in.text();
        s.state = static_cast<hipode::msg::ComponentState>(in.byte() % 5);  // one past the last, too
        s.items_in = in.number();
        s.items_out = in.number();
        for (int i = in.byte() % 12; i > 0; --i) s.reads.push_back(in.text());
        for (int i = in.byte() % 40; i > 0; --i) s.metric_names.push_back(in.text());
        for (int i = in.byte() % 40; i > 0; --i) s.metric_values.push_back(in.real());
        view.on_status(s, t);
        break;
      }
      case 1: {
        hipode::msg::LearnerReport r;
        r.learner = in.text();
        r.step = in.number();
        r.normalized_score = float(in.real());
        r.synthetic_seen = in.number();
        for (int i = in.byte() % 4; i > 0; --i) r.metric_names.push_back(in.text());
        view.on_report(r, t);
        break;
      }
      case 2: {
        hipode::msg::Heartbeat h;
        h.stream = in.text();
        h.writer_id = in.byte();
        h.writer_name = in.text();
        h.transitions_published = in.number();
        h.unavailable.push_back({in.number(), in.number()});
        view.on_heartbeat(h, t);
        break;
      }
      case 3: {
        hipode::msg::ReaderFeedback f;
        f.stream = in.text();
        f.writer_id = in.byte();
        f.reader_id = in.byte();
        f.reader_name = in.text();
        f.missing.push_back({in.number(), in.number()});
        f.complete = in.byte() & 1;
        view.on_feedback(f, t);
        break;
      }
      case 4: {
        hipode::msg::EndOfStream e;
        e.stream = in.text();
        e.writer_id = in.byte();
        e.reason = in.text();
        e.status = static_cast<hipode::msg::StreamStatus>(in.byte() % 3);
        view.on_end(e, t);
        break;
      }
      default: {
        hipode::msg::DatasetDescription d;
        d.stream = in.text();
        d.dataset = in.text();
        view.on_description(d, t);
      }
    }
  }
  const nlohmann::json j = view.snapshot(t);
  (void)j.dump(-1, ' ', false, nlohmann::json::error_handler_t::strict);  // throws on invalid UTF-8
  if (j.at("components").size() > limits.components || j.at("streams").size() > limits.streams ||
      j.at("learners").size() > limits.learners)
    __builtin_trap();
  for (const auto& c : j.at("components"))
    if (c.at("name").get<std::string>().size() > limits.text) __builtin_trap();
  for (const auto& l : j.at("learners"))
    if (l.at("points").size() > limits.points_per_learner) __builtin_trap();
}

void load_a_folder(const uint8_t* data, size_t size) {
  namespace fs = std::filesystem;
  static const fs::path dir = fuzz_scratch_path("-run");
  fs::create_directories(dir / "a");
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  std::ofstream(dir / "a/summary.json", std::ios::binary) << bytes;
  std::ofstream(dir / "record.json", std::ios::binary) << bytes;
  try {
    (void)hipode::dashboard::load_run_folder(dir.string());
  } catch (const std::runtime_error&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  feed_the_view(data, size);
  load_a_folder(data, size);
  return 0;
}
