// Accounted transition streams on top of the bus.
//
// A stream (e.g. "real", "synthetic") is published by one or more writers
// (shards). Every writer numbers its batches 0, 1, 2, ..., digests them,
// sends a heartbeat while it lives and ends with an EndOfStream record holding
// its counts and the sum of its digests. A reader tracks each writer's
// sequence numbers, names missing ranges, asks the writer to send them again
// (ReaderFeedback), and knows when it has everything, bit-exact, or that it
// never will (writer lost, aborted, data no longer kept).
//
// Topics of stream S:  hipode/S/transitions   TransitionBatch     stream_data
//                      hipode/S/end           EndOfStream         stream_control
//                      hipode/S/description   DatasetDescription  stream_control
//                      hipode/S/heartbeat     Heartbeat           heartbeat
//                      hipode/S/feedback      ReaderFeedback      stream_feedback
// DDS reliability alone is not trusted: docs/bus.md describes a Fast DDS ->
// Cyclone DDS case where a block of samples vanished with both sides content.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "bus/bus.hpp"
#include "bus/validate.hpp"

namespace hipode::bus {

struct StreamTopics {
  std::string data, end, description, heartbeat, feedback;
  static StreamTopics of(const std::string& stream);
};

uint64_t random_id();   // 64 random bits for writer and reader incarnations
bool restarts_left_from_environment();  // HIPODE_RESTARTS_LEFT > 0
uint64_t steady_ns();   // monotonic clock, nanoseconds

struct StreamWriterOptions {
  std::string stream = "real";
  // People's name for it, e.g. "produce/shard0", and the identity of the stream it writes: a writer
  // of the same name and a newer incarnation (a restarted shard) supersedes this one (docs/bus.md).
  std::string writer_name = "writer";
  uint64_t incarnation = 0;                // 0: the time of construction, ns since the epoch
  // Its process is restarted if it fails (the launcher's restart policy sets HIPODE_RESTARTS_LEFT): an
  // aborted end record says so, and readers wait writer_timeout for the next incarnation.
  bool restartable = restarts_left_from_environment();
  msg::Origin origin = msg::Origin::Real;
  std::string generator_id;                // for synthetic data: who made it
  uint32_t obs_dim = 0;
  uint32_t action_dim = 0;
  std::chrono::milliseconds heartbeat_period{200};
  std::chrono::milliseconds control_repeat{250};   // description and end record are written again this often
  // Batches kept in memory to send again on request; 0: all of them. Beyond
  // that, `regenerate` (if set) makes an old batch again from its source.
  size_t replay_capacity = 1024;
  // Fills `batch`'s arrays with transitions first_index .. +count-1 as first
  // published (a producer re-reads its file); false if it cannot. The writer
  // checks the digest, so a source that changed is refused, not resent.
  std::function<bool(uint64_t first_index, uint32_t count, msg::TransitionBatch& batch)> regenerate;
  // Fault injection for tests: these seqs are kept and counted but not sent
  // the first time, as in the silent loss of docs/bus.md.
  std::set<uint64_t> drop_first_send;
};

class StreamWriter {
 public:
  StreamWriter(Participant& participant, StreamWriterOptions options);
  ~StreamWriter();  // ends the stream as aborted if finish() was not called
  StreamWriter(const StreamWriter&) = delete;
  StreamWriter& operator=(const StreamWriter&) = delete;

  // Publishes the stream's description (transient-local: late joiners get it)
  // and repeats it every `control_repeat`: from Fast DDS to Cyclone DDS a
  // sample written before the reader's first heartbeat was seen to vanish.
  void describe(const msg::DatasetDescription& description);

  // An empty batch whose arrays keep the capacity of one that left the replay
  // store: filling it (resize, assign) allocates nothing in steady state.
  msg::TransitionBatch recycled_batch();

  // Numbers, digests, keeps (for replay) and publishes a batch. Fills the
  // header fields; the arrays must match count and the writer's dimensions.
  void publish(msg::TransitionBatch batch);

  // Publishes the end-of-stream record. The writer keeps answering replay
  // requests until it is destroyed.
  void finish(msg::StreamStatus status = msg::StreamStatus::Complete, const std::string& reason = "");

  // Waits until `count` distinct readers said they have the whole stream.
  // Returns how many had when it returned.
  size_t wait_for_complete_readers(size_t count, std::chrono::milliseconds timeout);
  // Which readers said they have the whole stream, and which asked for replays but have not (yet):
  // for the error when fewer than expected did.
  std::string readers_text() const;
  // Waits until `count` readers matched the data topic. Matching is not
  // readiness (see docs/bus.md); the accounting repairs what is lost anyway.
  bool wait_for_matched_readers(uint32_t count, std::chrono::milliseconds timeout);
  // Waits until every matched reader acknowledged every batch sent so far (they are in its DDS
  // history, whatever becomes of this process); false on timeout.
  bool wait_for_delivery(std::chrono::milliseconds timeout) {
    data_.flush();
    return data_.wait_for_acknowledgments(timeout);
  }

  uint64_t writer_id() const { return writer_id_; }
  uint64_t incarnation() const { return incarnation_; }
  uint64_t batches_published() const { return batches_published_; }
  uint64_t transitions_published() const { return transitions_published_; }
  uint64_t batches_resent() const { return batches_resent_; }
  uint64_t replay_requests() const { return replay_requests_; }
  const StreamWriterOptions& options() const { return options_; }

 private:
  void service_loop();
  void publish_heartbeat();
  void handle_feedback();
  void resend_pending();
  void repeat_control();

  StreamWriterOptions options_;
  StreamTopics topics_;
  uint64_t writer_id_;
  uint64_t incarnation_;
  Writer<msg::TransitionBatch> data_;
  Writer<msg::EndOfStream> end_;
  Writer<msg::DatasetDescription> description_;
  Writer<msg::Heartbeat> heartbeat_;
  Reader<msg::ReaderFeedback> feedback_;

  mutable std::mutex mutex_;                 // guards everything below
  std::condition_variable readers_changed_;
  std::deque<msg::TransitionBatch> kept_;    // batches kept_floor_ .. published-1
  std::vector<msg::TransitionBatch> spare_;  // evicted from kept_, for recycled_batch()
  uint64_t kept_floor_ = 0;
  struct Published {
    uint64_t first_index;
    uint32_t count;
    uint64_t digest;
  };
  std::vector<Published> published_;         // (seq) what each batch was, for regeneration
  uint64_t replay_floor() const;             // oldest seq that can be sent again
  std::set<uint64_t> pending_resend_;
  std::set<uint64_t> unavailable_;           // refused to resend; announced in heartbeats
  std::map<uint64_t, std::string> complete_readers_;  // reader_id -> name
  std::map<uint64_t, std::string> readers_heard_;     // reader_id -> name, from any feedback
  bool finished_ = false;
  uint64_t stream_digest_ = 0;
  std::optional<msg::DatasetDescription> description_sent_;
  std::optional<msg::EndOfStream> end_sent_;

  std::atomic<uint64_t> batches_published_{0};
  std::atomic<uint64_t> transitions_published_{0};
  std::atomic<uint64_t> batches_resent_{0};
  std::atomic<uint64_t> replay_requests_{0};
  std::atomic<bool> stop_{false};
  std::thread service_;
};

struct StreamReaderOptions {
  std::string stream = "real";
  std::string reader_name = "reader";
  uint32_t obs_dim = 0;                 // expected; 0: from the description, if any
  uint32_t action_dim = 0;
  uint32_t expected_writers = 0;        // 0: from the description, else every writer seen
  std::chrono::milliseconds writer_timeout{10000};  // silence after which a writer is lost
  std::chrono::milliseconds repair_timeout{1000};   // ask again for a range not yet repaired
  std::chrono::milliseconds tail_grace{300};        // wait this long for a tail before asking
  bool check_digest = true;
  bool check_finite = true;
  size_t errors_kept = 50;
  // While batches keep coming, let them gather this long before taking them:
  // one wake-up per batch costs more than the batch here (docs/bus.md).
  std::chrono::microseconds gather{300};
  // Batches taken per poll. Without a bound a reader slower than its writer never leaves take(): the
  // writer refills the DDS cache as fast as it is drained, and everything received piles up in this
  // process (hipode-bench-soak: 3.6 GB after 30M transitions). With it the rest waits in the DDS
  // reader cache, whose max_samples (deploy/qos) holds the writer back.
  size_t max_take = 512;
  // No batch is accepted before its dimensions can be checked: while neither these options nor a
  // description give them, batches wait (counted, not yet accepted) for the description this long
  // after the first of them came, and are checked then; past it they are taken unchecked (a
  // stream nobody describes), the report saying so.
  std::chrono::milliseconds description_grace{3000};
};

// Superseded: a newer incarnation of the same writer name took over its stream and what it had received.
enum class WriterState { Receiving, Complete, Aborted, Lost, Superseded };
const char* to_string(WriterState state);

struct WriterReport {
  uint64_t writer_id = 0;
  std::string writer_name;
  uint64_t incarnation = 0;
  WriterState state = WriterState::Receiving;
  uint64_t superseded_by = 0;           // writer_id of the incarnation that took over, once superseded
  uint64_t inherited_batches = 0;       // batches received from the older incarnations it superseded
  uint64_t conflicts = 0;               // batches of an incarnation that differ from the same seq already held
  uint64_t batches_received = 0;        // distinct seqs, accepted or rejected
  uint64_t batches_accepted = 0;
  uint64_t batches_rejected = 0;
  uint64_t duplicates = 0;
  uint64_t retransmissions = 0;         // distinct batches that came by replay
  uint64_t transitions_accepted = 0;
  uint64_t transitions_rejected = 0;
  uint64_t replay_requests = 0;
  std::optional<uint64_t> expected_batches;      // from the end record
  std::optional<uint64_t> expected_transitions;
  bool digest_ok = false;               // stream digest and counts match the end record
  std::string end_reason;
  std::vector<msg::SeqRange> missing;   // not received yet
  std::vector<msg::SeqRange> unrecoverable;  // no longer kept by the writer
};

struct StreamReport {
  std::string stream;
  bool complete = false;                // everything of every expected writer, bit-exact
  bool done = false;                    // complete, or can never be
  uint32_t expected_writers = 0;
  std::vector<WriterReport> writers;
  uint64_t batches_accepted = 0;
  uint64_t batches_rejected = 0;
  uint64_t transitions_accepted = 0;
  uint64_t transitions_rejected = 0;
  uint64_t superseded = 0;              // writer incarnations replaced by a newer one of the same name
  uint64_t foreign = 0;                 // batches of other streams or unknown writers' garbage
  uint64_t batches_held = 0;            // waiting for the description to check their dims
  bool dims_unchecked = false;          // batches were taken without known dims (no description came)
  std::vector<std::string> errors;
  nlohmann::json to_json() const;
  std::string summary() const;          // one line for people
};

class StreamReader {
 public:
  StreamReader(Participant& participant, StreamReaderOptions options);
  StreamReader(const StreamReader&) = delete;
  StreamReader& operator=(const StreamReader&) = delete;

  // Receives for at most `timeout`, appends accepted batches to `out` and
  // returns how many; also asks for repairs and tells writers when complete.
  size_t poll(std::vector<msg::TransitionBatch>& out, std::chrono::milliseconds timeout);

  bool complete() const;
  bool done() const;
  // After done(): keeps polling until every writer acknowledged that this
  // reader has its stream (so the writer can stop), the writer went silent,
  // every writer of the stream left (none matched), or the timeout passed.
  // Returns whether all acknowledged or left.
  bool settle(std::chrono::milliseconds timeout);
  StreamReport report() const;
  std::optional<msg::DatasetDescription> description() const { return description_; }
  uint64_t reader_id() const { return reader_id_; }
  std::chrono::milliseconds writer_timeout() const { return options_.writer_timeout; }

 private:
  // One per writer incarnation. Once superseded, its received seqs, digests and counts belong to its
  // successor, and its later batches are counted there: the seq space is the writer name's.
  struct WriterTrack {
    WriterReport report;
    std::vector<uint8_t> have;          // (seq) 1 once received
    std::vector<uint64_t> digests;      // (seq) digest of the batch received, to check later copies
    uint64_t prefix = 0;                // every seq below is received
    uint64_t next_live = 0;             // highest non-retransmitted seq seen + 1
    uint64_t received_end = 0;          // highest seq received + 1 (have.size() is a capacity)
    uint64_t published = 0;             // per the latest heartbeat
    uint64_t replay_floor = 0;
    std::vector<msg::SeqRange> unavailable;  // per the latest heartbeat
    uint64_t digest_sum = 0;
    uint64_t last_heard_ns = 0;
    uint64_t last_data_ns = 0;
    uint64_t last_request_ns = 0;
    uint64_t last_complete_notice_ns = 0;
    bool completion_acknowledged = false;  // the writer's heartbeat lists this reader
    std::optional<msg::EndOfStream> end;
    std::string conflict;               // why its incarnations cannot make one stream, once they differ
  };

  void accept(msg::TransitionBatch& batch, std::vector<msg::TransitionBatch>& out, size_t& accepted);
  // Validates a counted batch and hands it out (or counts it rejected).
  void deliver(WriterTrack& w, msg::TransitionBatch& batch, std::vector<msg::TransitionBatch>& out, size_t& accepted);
  bool dims_known() const;
  void release_held(std::vector<msg::TransitionBatch>& out, size_t& accepted, uint64_t now);
  // The track of a writer incarnation, made (and ordered against its name's other incarnations) on
  // first sight.
  WriterTrack& track(uint64_t writer_id, const std::string& name, uint64_t incarnation);
  // The newest incarnation of w's name: w itself unless superseded.
  WriterTrack& current(WriterTrack& w);
  void supersede(WriterTrack& older, WriterTrack& newer);
  size_t live_writers() const;          // tracks not superseded
  void note_error(const std::string& message);
  void update_states(uint64_t now);
  std::vector<msg::SeqRange> missing_ranges(const WriterTrack& w, uint64_t end) const;
  uint64_t known_end(const WriterTrack& w) const;
  void send_feedback(WriterTrack& w, std::vector<msg::SeqRange> missing, bool complete);
  uint32_t expected_writers() const;
  BatchExpectation expectation() const;

  StreamReaderOptions options_;
  StreamTopics topics_;
  uint64_t reader_id_;
  Reader<msg::TransitionBatch> data_;
  Reader<msg::EndOfStream> end_;
  Reader<msg::DatasetDescription> description_reader_;
  Reader<msg::Heartbeat> heartbeat_;
  Writer<msg::ReaderFeedback> feedback_;

  std::map<uint64_t, WriterTrack> writers_;
  std::map<std::string, uint64_t> newest_;   // writer name -> writer_id of its newest incarnation
  std::optional<msg::DatasetDescription> description_;
  uint64_t foreign_ = 0;
  uint64_t rejections_logged_ = 0;
  std::vector<std::string> errors_;
  std::vector<msg::TransitionBatch> incoming_;
  std::vector<msg::TransitionBatch> held_;   // counted, waiting for the description (see description_grace)
  uint64_t first_held_ns_ = 0;
  bool dims_unchecked_ = false;
  uint64_t last_check_ns_ = 0;
  bool streaming_ = false;            // the last poll took data
};

// settle() on every done reader of one process until all writers acknowledged, each writer not
// acknowledging has been silent for its reader's writer_timeout or left, or `stop` is set. A cut link
// can hold a notice for seconds, so the bound is the readers' longest writer_timeout (plus the
// 5 s a live writer takes to answer), not a few seconds. Returns whether all acknowledged.
bool settle_all(const std::vector<std::unique_ptr<StreamReader>>& readers, const std::atomic<bool>* stop = nullptr);

}  // namespace hipode::bus
