// hipode-send-pattern: publishes a deterministic test-pattern transition
// stream with full accounting. For interoperability tests between vendors
// (pair it with hipode-verify-stream), benchmarks and fault injection.
#include <spdlog/spdlog.h>

#include <csignal>
#include <iostream>
#include <thread>

#include "bus/cli.hpp"
#include "bus/pattern.hpp"
#include "bus/stream.hpp"
#include "runtime/announce.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;
using namespace std::chrono_literals;

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{"Publish a deterministic test-pattern transition stream (see hipode-verify-stream)."};
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  std::string stream = "real", name = "send-pattern";
  uint64_t transitions = 500000, seed = 1;
  uint32_t batch = 256, obs_dim = 11, action_dim = 3, wait_readers = 0, expect_readers = 0;
  double linger_s = 30, wait_readers_s = 30, rate = 0;
  std::vector<uint64_t> nan_batches, inf_batches, drop_batches;
  int64_t pause_after = -1;
  size_t replay_capacity = 1024;
  bool cycle = false, json = false;
  app.add_option("--stream", stream, "stream name")->capture_default_str();
  app.add_option("--name", name, "this writer's name in reports")->capture_default_str();
  app.add_option("--transitions", transitions, "transitions to publish")->capture_default_str();
  app.add_option("--batch", batch, "transitions per batch")->check(CLI::Range(1u, 1u << 20))->capture_default_str();
  app.add_option("--obs-dim", obs_dim, "observation dimension")->check(CLI::Range(1u, 4096u))->capture_default_str();
  app.add_option("--action-dim", action_dim, "action dimension")->check(CLI::Range(1u, 4096u))->capture_default_str();
  app.add_option("--seed", seed, "pattern seed (the reader's --pattern-seed)")->capture_default_str();
  bus::add_wait_for_readers_options(app, wait_readers, wait_readers_s);
  bus::add_expect_readers_options(app, expect_readers, linger_s);
  bus::add_replay_capacity_option(app, replay_capacity);
  bus::add_rate_option(app, rate);
  app.add_option("--nan-in-batch", nan_batches, "fault injection: put a NaN in these batches");
  app.add_option("--inf-in-batch", inf_batches, "fault injection: put an Inf in these batches");
  app.add_option("--drop-batch", drop_batches, "fault injection: do not send these batches the first time (silent loss)");
  app.add_option("--pause-after", pause_after,
                 "fault injection: stop after this many batches, wait until the readers acknowledged them, say "
                 "'paused' and hang (to be killed)");
  app.add_flag("--cycle", cycle, "benchmark mode: reuse 64 pre-made batches instead of making each (readers: no pattern check)");
  app.add_flag("--json", json, "print a JSON summary on stdout");
  CLI11_PARSE(app, argc, argv);
  bus_options.apply_logging();

  try {
    auto participant = bus::make_participant(bus_options.config(name));
    bus::StreamWriterOptions options;
    options.stream = stream;
    options.writer_name = name;
    options.obs_dim = obs_dim;
    options.action_dim = action_dim;
    options.replay_capacity = replay_capacity;
    // The pattern can be made again, so any batch can be repaired (a dataset
    // producer re-reads its file the same way).
    std::vector<msg::TransitionBatch> premade;
    if (cycle) {
      for (uint64_t i = 0; i < 64; ++i) bus::fill_pattern(premade.emplace_back(), seed, i * batch, batch, obs_dim, action_dim);
    }
    options.regenerate = [&](uint64_t first, uint32_t count, msg::TransitionBatch& out) {
      if (cycle && count == batch) out = premade[(first / batch) % premade.size()];
      else bus::fill_pattern(out, seed, first, count, obs_dim, action_dim);
      return true;
    };
    options.drop_first_send.insert(drop_batches.begin(), drop_batches.end());
    bus::StreamWriter writer(*participant, options);

    msg::DatasetDescription description;
    description.stream = stream;
    description.task = "pattern";
    description.dataset = "pattern-seed" + std::to_string(seed);
    description.source = "hipode-send-pattern";
    description.obs_dim = obs_dim;
    description.action_dim = action_dim;
    description.transition_count = transitions;
    description.writer_count = 1;
    writer.describe(description);

    if (wait_readers && !writer.wait_for_matched_readers(wait_readers, std::chrono::milliseconds(int64_t(wait_readers_s * 1000))))
      spdlog::warn("fewer than {} readers matched after {} s; publishing anyway", wait_readers, wait_readers_s);

    const uint64_t batches = (transitions + batch - 1) / batch;
    spdlog::info("publishing {} transitions in {} batches of {} on stream '{}' ({})", transitions, batches, batch,
                 stream, participant->config().describe());
    const auto start = std::chrono::steady_clock::now();
    auto next_report = start + 2s;
    for (uint64_t b = 0; b < batches; ++b) {
      if (pause_after >= 0 && b == static_cast<uint64_t>(pause_after)) {
        // "paused" means delivered: whoever kills us next knows the readers have every batch so far
        // (a fixed wait raced their delivery on a loaded machine, docs/results.md "Flakes seen").
        if (!writer.wait_for_delivery(std::chrono::milliseconds(int64_t(wait_readers_s * 1000))))
          spdlog::warn("the readers did not acknowledge the first {} batches within {} s", b, wait_readers_s);
        spdlog::warn("pausing after {} batches as asked (--pause-after); waiting to be killed", b);
        runtime::announce(json, "paused", b);
        for (;;) std::this_thread::sleep_for(1s);
      }
      const uint32_t count = static_cast<uint32_t>(std::min<uint64_t>(batch, transitions - b * batch));
      msg::TransitionBatch out = writer.recycled_batch();
      if (cycle && count == batch) {
        out = premade[b % premade.size()];
      } else {
        bus::fill_pattern(out, seed, b * batch, count, obs_dim, action_dim);
      }
      if (std::find(nan_batches.begin(), nan_batches.end(), b) != nan_batches.end()) out.obs[out.obs.size() / 2] = NAN;
      if (std::find(inf_batches.begin(), inf_batches.end(), b) != inf_batches.end()) out.rewards.back() = INFINITY;
      writer.publish(std::move(out));
      if (rate > 0) std::this_thread::sleep_until(start + std::chrono::microseconds(int64_t((b + 1) * 1e6 / rate)));
      if (std::chrono::steady_clock::now() > next_report) {
        spdlog::info("published {} of {} batches", b + 1, batches);
        next_report += 2s;
      }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    writer.finish();
    runtime::announce(json, "published", writer.batches_published());
    spdlog::info("published {} transitions in {:.2f} s ({:.0f} transitions/s)", writer.transitions_published(),
                 seconds, writer.transitions_published() / std::max(seconds, 1e-9));

    size_t complete = 0;
    if (expect_readers) {
      complete = writer.wait_for_complete_readers(expect_readers, std::chrono::milliseconds(int64_t(linger_s * 1000)));
      if (complete < expect_readers)
        spdlog::error("only {} of {} readers reported the whole stream within {} s; {}", complete, expect_readers,
                      linger_s, writer.readers_text());
    }
    if (json) {
      nlohmann::json j{{"stream", stream},
                       {"writer", name},
                       {"vendor", bus_options.vendor},
                       {"batches", writer.batches_published()},
                       {"transitions", writer.transitions_published()},
                       {"seconds", seconds},
                       {"replay_requests", writer.replay_requests()},
                       {"batches_resent", writer.batches_resent()},
                       {"complete_readers", complete}};
      std::cout << j.dump() << std::endl;
    }
    return complete < expect_readers ? 3 : 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
}
