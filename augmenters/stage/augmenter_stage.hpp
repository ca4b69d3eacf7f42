// hipode-augment's stage as a class: a method's models (HIPODE by default; method.hpp) learned on one
// shard of a dataset and the synthetic transitions made from them (augmenters/README.md).
//   online : reads a dataset stream, keeps the episodes of its shard (episode_id % shards == shard),
//            publishes on out_stream with full accounting;
//   offline: reads a D4RL file, writes out_file, optionally publishes too.
// The run folder holds the checkpoint (a restarted shard resumes), losses, diagnostics and PNG
// histograms. hipode-augment (augmenters/augment_main.cpp) parses its options into an
// AugmenterStageConfig and runs this.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "bus/bus.hpp"
#include "bus/stream.hpp"
#include "bus/status.hpp"
#include "method.hpp"

namespace hipode::augment {

struct AugmenterStageConfig {
  std::string method = "hipode";       // a registered method (method.hpp: registered_methods())
  MethodOptions options;               // its training options and settings
  std::string in_file;                 // set: offline, from this D4RL file
  std::string in_stream = "real";      // online: the dataset stream
  std::uint32_t input_writers = 0;     // writers of the input stream (0: from its description)
  double input_timeout_s = 600;        // wait this long for the whole input stream
  double writer_timeout_s = 10;        // an input writer silent this long is lost
  std::uint32_t shard = 0, shards = 1;
  std::string out_stream;              // "": online "synthetic", offline none (unless publish_offline)
  std::string out_file;                // a D4RL file of the synthetic transitions
  bool publish_offline = false;        // offline: also publish on out_stream
  std::string run_dir;                 // "": runs/augment/shard<k>
  std::string name;                    // on the bus; "": augment/shard<k>
  std::string task_name;               // "": the dataset's
  bool fresh = false;                  // ignore a checkpoint in run_dir
  std::int64_t checkpoint_every = 2000;
  std::uint32_t batch = 256;           // transitions per published batch
  std::uint32_t expect_readers = 0;    // after publishing, wait until this many readers have it all
  double linger_s = 60;                // that long
  double publish_rate = 0;             // batches per second; 0: as fast as the bus takes them
  // Published batches kept in memory for repairs (0: all); older ones are made again from the
  // synthetic rows, as a producer makes them again from its file.
  std::size_t replay_capacity = bus::StreamWriterOptions{}.replay_capacity;
  std::set<std::uint64_t> drop_first_send;  // fault injection for tests (bus::StreamWriterOptions)
  // Called after each block of states generation has done (done of total): progress, and where a
  // test stops the stage mid-generation.
  std::function<void(std::size_t done, std::size_t total)> on_generating;

  bool offline() const { return !in_file.empty(); }
  // After resolve(): whether the stage needs a bus participant.
  bool needs_bus() const { return !offline() || !out_stream.empty(); }
  // Fills the defaults and checks the combination; returns what is wrong, or "".
  std::string resolve();
};

struct AugmenterStageResult {
  int exit_code = 2;            // 0 done; 1 input incomplete, readers missing or interrupted
                                // (the checkpoint is kept); 2 an error
  nlohmann::json diagnostics;   // diagnostics.json, what hipode-augment --json prints (empty on 1 by
                                // interruption and on 2)
};

class AugmenterStage {
 public:
  // `participant`: the bus when config.needs_bus(), else nullptr.
  AugmenterStage(AugmenterStageConfig config, bus::Participant* participant);
  ~AugmenterStage();
  AugmenterStage(const AugmenterStage&) = delete;
  AugmenterStage& operator=(const AugmenterStage&) = delete;

  // Receives or reads the shard, trains (resuming a checkpoint), generates, writes and publishes.
  // `stop` (SIGINT, SIGTERM): checkpoint and exit code 1. `on_ready` runs once the input is being
  // received (online) or has been read (offline).
  AugmenterStageResult run(const std::atomic<bool>& stop, const std::function<void()>& on_ready = {});

 private:
  AugmenterStageResult run_stages(const std::atomic<bool>& stop, const std::function<void()>& on_ready);
  void report_status(const std::string& detail, std::uint64_t in, std::uint64_t out);

  AugmenterStageConfig config_;
  bus::Participant* participant_;
  std::unique_ptr<bus::StatusPublisher> status_;
};

}  // namespace hipode::augment
