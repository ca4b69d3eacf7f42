// Vendor-neutral C++ twins of the types in idl/hipode.idl.
//
// Stages use only these; the Fast DDS and Cyclone DDS backends convert them
// to and from their generated types (message_fields.hpp lists the fields once).
// Keep this file, the IDL and message_fields.hpp in step: the interop tests
// fail on any field that one side forgets.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hipode::msg {

enum class Origin : uint32_t { Real = 0, Synthetic = 1 };
enum class StreamStatus : uint32_t { Complete = 0, Aborted = 1 };
enum class ComponentState : uint32_t { Starting = 0, Running = 1, Done = 2, Failed = 3 };

const char* to_string(Origin origin);
const char* to_string(StreamStatus status);
const char* to_string(ComponentState state);

// `count` transitions of one writer; arrays are flat and row-major.
struct TransitionBatch {
  std::string stream;
  uint64_t writer_id = 0;
  std::string writer_name;
  uint64_t incarnation = 0;         // writer start, ns since the epoch: the newest of a name supersedes (docs/bus.md)
  uint64_t seq = 0;                 // 0, 1, 2, ... per writer
  uint64_t first_index = 0;         // index of transition 0 in the writer's stream
  bool retransmission = false;
  uint64_t digest = 0;              // payload_digest(*this), set by StreamWriter
  Origin origin = Origin::Real;
  std::string generator_id;
  uint32_t obs_dim = 0;
  uint32_t action_dim = 0;
  uint32_t count = 0;
  std::vector<float> obs;           // (count x obs_dim)
  std::vector<float> actions;       // (count x action_dim)
  std::vector<float> rewards;       // (count)
  std::vector<float> next_obs;      // (count x obs_dim)
  std::vector<uint8_t> terminals;   // (count) 0 or 1
  std::vector<uint8_t> timeouts;    // (count) 0 or 1
  std::vector<int64_t> episode_ids; // (count)
  std::vector<int32_t> step_ids;    // (count)

  // Sizes the arrays for `n` transitions of the given dimensions.
  void resize(uint32_t n, uint32_t obs_dimension, uint32_t action_dimension);
  // Bytes of payload (the arrays), for throughput figures.
  size_t payload_bytes() const;
};

struct DatasetDescription {
  std::string stream;               // key
  std::string task;
  std::string dataset;
  std::string source;
  uint32_t obs_dim = 0;
  uint32_t action_dim = 0;
  uint64_t transition_count = 0;
  uint64_t episode_count = 0;
  uint32_t writer_count = 0;
  std::vector<float> obs_mean;      // (obs_dim)
  std::vector<float> obs_std;       // (obs_dim)
  float reward_mean = 0;
  float reward_std = 0;
};

struct EndOfStream {
  std::string stream;
  uint64_t writer_id = 0;           // key
  std::string writer_name;
  uint64_t incarnation = 0;
  StreamStatus status = StreamStatus::Complete;
  std::string reason;
  uint64_t batch_count = 0;
  uint64_t transition_count = 0;
  uint64_t stream_digest = 0;       // sum of batch digests mod 2^64
  bool described = false;           // a DatasetDescription was published: readers wait for it
  bool restartable = false;         // aborted, but its stage restarts: readers wait for the next incarnation
};

struct SeqRange {
  uint64_t first = 0;
  uint64_t last = 0;                // inclusive
  friend bool operator==(const SeqRange&, const SeqRange&) = default;
};

struct Heartbeat {
  std::string stream;
  uint64_t writer_id = 0;           // key
  std::string writer_name;
  uint64_t incarnation = 0;
  uint64_t batches_published = 0;
  uint64_t transitions_published = 0;
  uint64_t replay_floor = 0;
  uint64_t time_ns = 0;
  std::vector<uint64_t> complete_readers;  // acknowledges ReaderFeedback.complete
  std::vector<SeqRange> unavailable;       // seqs the writer can no longer send
  uint64_t batches_resent = 0;
};

struct ReaderFeedback {
  std::string stream;
  uint64_t writer_id = 0;           // key (with reader_id)
  uint64_t reader_id = 0;           // key
  std::string reader_name;
  std::vector<SeqRange> missing;
  bool complete = false;
  uint64_t batches_received = 0;
  uint64_t batches_rejected = 0;
  uint64_t batches_repaired = 0;
};

struct ComponentStatus {
  std::string component_name;       // key
  std::string role;
  std::string vendor;
  int32_t pid = 0;
  ComponentState state = ComponentState::Starting;
  std::string detail;
  uint64_t items_in = 0;
  uint64_t items_out = 0;
  uint64_t time_ns = 0;
  std::vector<std::string> reads;   // stream names
  std::vector<std::string> writes;
  std::vector<std::string> metric_names;
  std::vector<double> metric_values;  // one per name
};

struct LearnerReport {
  std::string learner;              // key
  std::string algorithm;
  uint64_t step = 0;
  uint64_t real_seen = 0;
  uint64_t synthetic_seen = 0;
  float eval_return_mean = 0;
  float eval_return_std = 0;
  float normalized_score = 0;
  float best_normalized_score = 0;
  std::vector<std::string> metric_names;
  std::vector<float> metric_values;
};

}  // namespace hipode::msg
