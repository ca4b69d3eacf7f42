// Datasets on the bus: the stream's DatasetDescription from a Dataset, episode sharding, and
// one publishing loop shared by hipode-produce, hipode-collect and hipode-augment (rows <->
// batches <-> replay: transition_rows.hpp). Target hipode_dataset_stream
// (hipode_bus, hipode::data, hipode_learners); include as "streaming/dataset_stream.hpp".
#pragma once

#include "data/dataset.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bus/bus.hpp"
#include "bus/messages.hpp"
#include "bus/stream.hpp"
#include "streaming/transition_rows.hpp"

namespace hipode::streaming {

// The plan of shard `shard` of `shards` (transition_rows.hpp, ShardPlan). Throws
// std::invalid_argument if shard >= shards or shards == 0.
ShardPlan plan_shard(const data::Dataset& dataset, uint32_t shard, uint32_t shards);

// Description of the WHOLE dataset: dims, transition and episode counts, obs mean/std and
// reward mean/std (population std, computed in double). task/dataset/source are the caller's.
msg::DatasetDescription describe_dataset(const data::Dataset& dataset, const std::string& stream,
                                         uint32_t writer_count);

// The task a file says it is about: metadata "task", "env_name", "env" or "environment"
// (D4RL-style names such as "hopper-medium-v2" are reduced to the task, "hopper"); empty if none.
std::string task_from_metadata(const data::Dataset& dataset);

struct PublishSummary {
  uint64_t batches = 0;
  uint64_t transitions = 0;
  double seconds = 0;                       // first to last publish
  uint64_t replay_requests = 0;
  uint64_t batches_resent = 0;
  size_t complete_readers = 0;
  std::string readers;                      // StreamWriter::readers_text() at the end
  bool aborted = false;
  std::string abort_reason;
};

struct PublishOptions {
  std::string stream = "real";
  std::string writer_name = "produce/shard0";
  msg::Origin origin = msg::Origin::Real;   // synthetic: e.g. re-publishing a recorded augmenter stream
  std::string generator_id;                 // for synthetic data: who made it
  uint32_t batch = 256;
  double rate = 0;                          // batches per second, 0: as fast as the bus takes them
  uint32_t wait_readers = 0;                // matched readers to wait for before publishing
  std::chrono::milliseconds wait_readers_timeout{30000};
  uint32_t expect_readers = 0;              // readers that must report the whole stream at the end
  std::chrono::milliseconds linger{30000};  // how long to wait for them
  // Batches kept in memory; older ones are made again from the dataset.
  size_t replay_capacity = bus::StreamWriterOptions{}.replay_capacity;
  const std::atomic<bool>* stop = nullptr;  // set (e.g. by a signal): end the stream as aborted
  // Called before publishing (after the description and the wait), e.g. to print "publishing".
  std::function<void(uint64_t transitions, uint64_t batches)> on_start;
  // Called once the end record is out, before waiting for readers (e.g. to print "published").
  std::function<void(const PublishSummary&)> on_finished;
  // Called after each batch with the transitions published so far (e.g. for a status line).
  std::function<void(uint64_t transitions)> on_progress;
};

// The options of the writer publish_dataset publishes on (stream, names, origin, dims, replay
// capacity; no regenerate callback: the caller's rows give it). For a stage that must have its
// stream up long before it has the rows to publish (the augmenter, whose heartbeats tell readers
// it is coming while it trains), then publishes them with publish_rows.
bus::StreamWriterOptions shard_writer_options(const PublishOptions& options, uint32_t obs_dim, uint32_t action_dim);

// The shard's batches on `writer` (described already), then EndOfStream (aborted with the reason
// if stopped or if publishing throws; the exception is rethrown after the end record), then
// answers replay requests until expect_readers readers have everything, linger ends or a stop.
PublishSummary publish_rows(bus::StreamWriter& writer, const data::Dataset& dataset, const ShardPlan& plan,
                            const PublishOptions& options);

// A writer for the shard (its batches made again from `dataset` for repairs), the description,
// the wait for wait_readers, then publish_rows.
PublishSummary publish_dataset(bus::Participant& participant, const data::Dataset& dataset, const ShardPlan& plan,
                               const msg::DatasetDescription& description, const PublishOptions& options);

}  // namespace hipode::streaming
