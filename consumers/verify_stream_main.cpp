// hipode-verify-stream: subscribes to a transition stream, checks its
// accounting (and, for test-pattern streams, every bit), reports throughput.
// Exit code: 0 complete and correct, 1 incomplete, rejected batches or wrong bits,
// 2 error.
#include <spdlog/spdlog.h>

#include <iostream>

#include "bus/cli.hpp"
#include "bus/pattern.hpp"
#include "bus/stream.hpp"
#include "runtime/announce.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;
using namespace std::chrono_literals;

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{"Receive a transition stream and verify its accounting (and its bits, for test patterns)."};
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  std::string stream = "real", name = "verify-stream";
  uint32_t obs_dim = 0, action_dim = 0, writers = 0;
  uint64_t pattern_seed = 0;
  double timeout_s = 120, writer_timeout_s = 10;
  bool json = false;
  int64_t gather_us = 300;
  app.add_option("--stream", stream, "stream name")->capture_default_str();
  app.add_option("--name", name, "this reader's name in reports")->capture_default_str();
  app.add_option("--obs-dim", obs_dim, "expected observation dimension (0: from the stream's description)")
      ->capture_default_str();
  app.add_option("--action-dim", action_dim, "expected action dimension (0: from the description)")
      ->capture_default_str();
  app.add_option("--writers", writers, "writers (shards) to expect (0: from the description)")->capture_default_str();
  app.add_option("--pattern-seed", pattern_seed, "check every batch against hipode-send-pattern's pattern of this seed (0: off)")
      ->capture_default_str();
  app.add_option("--timeout", timeout_s, "give up after this many seconds")->capture_default_str();
  bus::add_writer_timeout_option(app, writer_timeout_s);
  app.add_option("--gather-us", gather_us, "while batches keep coming, let them gather this long between takes")
      ->capture_default_str();
  app.add_flag("--json", json, "print the stream report as JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  bus_options.apply_logging();

  try {
    auto participant = bus::make_participant(bus_options.config(name));
    bus::StreamReaderOptions options;
    options.stream = stream;
    options.reader_name = name;
    options.obs_dim = obs_dim;
    options.action_dim = action_dim;
    options.expected_writers = writers;
    options.gather = std::chrono::microseconds(gather_us);
    options.writer_timeout = std::chrono::milliseconds(int64_t(writer_timeout_s * 1000));
    bus::StreamReader reader(*participant, options);
    runtime::announce(json, "ready");

    std::vector<msg::TransitionBatch> batches;
    uint64_t pattern_errors = 0, bytes = 0, transitions = 0;
    std::vector<std::string> pattern_messages;
    std::optional<std::chrono::steady_clock::time_point> first, last;
    const auto start = std::chrono::steady_clock::now();
    auto next_report = start + 2s;
    bool timed_out = false;
    while (!reader.done()) {
      batches.clear();
      reader.poll(batches, 50ms);
      if (!batches.empty()) {
        last = std::chrono::steady_clock::now();
        if (!first) first = last;
      }
      for (const auto& b : batches) {
        bytes += b.payload_bytes();
        transitions += b.count;
        if (pattern_seed) {
          const std::string problem = bus::check_pattern(b, pattern_seed);
          if (!problem.empty()) {
            ++pattern_errors;
            if (pattern_messages.size() < 20) pattern_messages.push_back("batch " + std::to_string(b.seq) + ": " + problem);
            spdlog::error("batch {}: {}", b.seq, problem);
          }
        }
      }
      const auto now = std::chrono::steady_clock::now();
      if (now > next_report) {
        spdlog::info("{}", reader.report().summary());
        next_report += 2s;
      }
      if (now - start > std::chrono::milliseconds(int64_t(timeout_s * 1000))) {
        timed_out = true;
        spdlog::error("gave up after {} s (--timeout)", timeout_s);
        break;
      }
    }
    if (!timed_out && !reader.settle(5s)) spdlog::warn("not every writer acknowledged this reader's completion");
    const bus::StreamReport report = reader.report();
    const double seconds = first ? std::chrono::duration<double>(*last - *first).count() : 0.0;
    spdlog::info("{}", report.summary());
    const bool ok = report.complete && report.batches_rejected == 0 && pattern_errors == 0 && !timed_out;
    if (json) {
      nlohmann::json j = report.to_json();
      j["vendor"] = bus_options.vendor;
      j["timed_out"] = timed_out;
      j["pattern_checked"] = pattern_seed != 0;
      j["pattern_errors"] = pattern_errors;
      j["pattern_messages"] = pattern_messages;
      j["seconds_first_to_last"] = seconds;
      j["transitions_per_s"] = seconds > 0 ? transitions / seconds : 0.0;
      j["megabytes_per_s"] = seconds > 0 ? bytes / seconds / 1e6 : 0.0;
      j["payload_bytes"] = bytes;
      j["ok"] = ok;
      std::cout << j.dump() << std::endl;
    }
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
}
