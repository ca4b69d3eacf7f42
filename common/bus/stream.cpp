#include "bus/stream.hpp"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <random>
#include <sstream>

#include "bus/digest.hpp"

namespace hipode::bus {

using namespace std::chrono_literals;

StreamTopics StreamTopics::of(const std::string& stream) {
  const std::string base = "hipode/" + stream + "/";
  return {base + "transitions", base + "end", base + "description", base + "heartbeat", base + "feedback"};
}

uint64_t random_id() {
  static std::mutex mutex;
  static std::mt19937_64 rng = [] {
    std::random_device device;
    std::seed_seq seed{device(), device(), static_cast<unsigned>(getpid()),
                       static_cast<unsigned>(std::chrono::system_clock::now().time_since_epoch().count())};
    return std::mt19937_64(seed);
  }();
  std::lock_guard lock(mutex);
  uint64_t id = 0;
  while (id == 0) id = rng();
  return id;
}

bool restarts_left_from_environment() {
  const char* left = std::getenv("HIPODE_RESTARTS_LEFT");
  return left && std::atoi(left) > 0;
}

uint64_t steady_ns() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count());
}

namespace {
std::string hex(uint64_t v) {
  std::ostringstream s;
  s << std::hex << v;
  return s.str();
}
uint64_t ms_to_ns(std::chrono::milliseconds ms) { return static_cast<uint64_t>(ms.count()) * 1000000ull; }

// "; missing seqs 1..4, 6..7" (the first ten ranges), or "" for none.
std::string describe_ranges(const std::vector<msg::SeqRange>& ranges) {
  if (ranges.empty()) return "";
  std::string out = "; missing seqs ";
  for (std::size_t i = 0; i < ranges.size() && i < 10; ++i)
    out += (i ? ", " : "") + (ranges[i].first == ranges[i].last
                                  ? std::to_string(ranges[i].first)
                                  : std::to_string(ranges[i].first) + ".." + std::to_string(ranges[i].last));
  if (ranges.size() > 10) out += ", ... (" + std::to_string(ranges.size()) + " ranges)";
  return out;
}
}  // namespace

// ================================ writer ==========================================

StreamWriter::StreamWriter(Participant& participant, StreamWriterOptions options)
    : options_(std::move(options)),
      topics_(StreamTopics::of(options_.stream)),
      writer_id_(random_id()),
      incarnation_(options_.incarnation ? options_.incarnation
                                        : uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                       std::chrono::system_clock::now().time_since_epoch())
                                                       .count())) {
  if (options_.obs_dim == 0 || options_.action_dim == 0)
    throw BusError("stream '" + options_.stream + "': a writer needs obs_dim and action_dim");
  data_ = participant.writer<msg::TransitionBatch>(topics_.data, "stream_data");
  end_ = participant.writer<msg::EndOfStream>(topics_.end, "stream_control");
  description_ = participant.writer<msg::DatasetDescription>(topics_.description, "stream_control");
  heartbeat_ = participant.writer<msg::Heartbeat>(topics_.heartbeat, "heartbeat");
  feedback_ = participant.reader<msg::ReaderFeedback>(topics_.feedback, "stream_feedback");
  service_ = std::thread([this] { service_loop(); });
}

StreamWriter::~StreamWriter() {
  try {
    if (!finished_) finish(msg::StreamStatus::Aborted, "writer stopped before the end of its stream");
    publish_heartbeat();  // a last acknowledgement of complete readers (heartbeats are best-effort)
  } catch (const std::exception& e) {
    spdlog::error("stream '{}': could not publish the end record: {}", options_.stream, e.what());
  }
  stop_ = true;
  if (service_.joinable()) service_.join();
}

void StreamWriter::describe(const msg::DatasetDescription& description) {
  {
    std::lock_guard lock(mutex_);
    description_sent_ = description;
  }
  description_.write(description);
}

void StreamWriter::repeat_control() {
  std::optional<msg::DatasetDescription> description;
  std::optional<msg::EndOfStream> end;
  {
    std::lock_guard lock(mutex_);
    description = description_sent_;
    end = end_sent_;
  }
  if (description) description_.write(*description);
  if (end) end_.write(*end);
}

void StreamWriter::publish(msg::TransitionBatch batch) {
  if (finished_) throw BusError("stream '" + options_.stream + "': publish after finish");
  if (batch.obs_dim != options_.obs_dim || batch.action_dim != options_.action_dim)
    throw BusError("stream '" + options_.stream + "': batch dimensions " + std::to_string(batch.obs_dim) + "/" +
                   std::to_string(batch.action_dim) + " differ from the writer's " + std::to_string(options_.obs_dim) +
                   "/" + std::to_string(options_.action_dim));
  batch.stream = options_.stream;
  batch.writer_id = writer_id_;
  batch.writer_name = options_.writer_name;
  batch.incarnation = incarnation_;
  batch.seq = batches_published_;
  batch.first_index = transitions_published_;
  batch.retransmission = false;
  batch.origin = options_.origin;
  batch.generator_id = options_.generator_id;
  batch.digest = payload_digest(batch);
  if (!options_.drop_first_send.count(batch.seq)) data_.write(batch);
  const uint64_t count = batch.count;
  {
    std::lock_guard lock(mutex_);
    stream_digest_ += batch.digest;
    if (options_.regenerate) published_.push_back({batch.first_index, batch.count, batch.digest});
    kept_.push_back(std::move(batch));
    if (options_.replay_capacity && kept_.size() > options_.replay_capacity) {
      if (spare_.size() < 4) spare_.push_back(std::move(kept_.front()));
      kept_.pop_front();
      ++kept_floor_;
    }
  }
  transitions_published_ += count;
  ++batches_published_;
}

msg::TransitionBatch StreamWriter::recycled_batch() {
  std::lock_guard lock(mutex_);
  if (spare_.empty()) return {};
  msg::TransitionBatch batch = std::move(spare_.back());
  spare_.pop_back();
  return batch;
}

void StreamWriter::finish(msg::StreamStatus status, const std::string& reason) {
  msg::EndOfStream end;
  {
    std::lock_guard lock(mutex_);
    if (finished_) return;
    finished_ = true;
    end.stream_digest = stream_digest_;
  }
  end.stream = options_.stream;
  end.writer_id = writer_id_;
  end.writer_name = options_.writer_name;
  end.incarnation = incarnation_;
  end.status = status;
  end.restartable = status == msg::StreamStatus::Aborted && options_.restartable;
  end.reason = reason;
  end.batch_count = batches_published_;
  end.transition_count = transitions_published_;
  {
    std::lock_guard lock(mutex_);
    end.described = description_sent_.has_value();
    end_sent_ = end;
  }
  data_.flush();  // the last batches before the record that counts them
  end_.write(end);
  publish_heartbeat();
  if (status == msg::StreamStatus::Aborted)
    spdlog::warn("stream '{}' writer '{}': ended as aborted after {} batches: {}", options_.stream,
                 options_.writer_name, end.batch_count, reason);
}

size_t StreamWriter::wait_for_complete_readers(size_t count, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  readers_changed_.wait_for(lock, timeout, [&] { return complete_readers_.size() >= count; });
  return complete_readers_.size();
}

std::string StreamWriter::readers_text() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> complete, incomplete;
  for (const auto& [id, name] : complete_readers_) complete.push_back(name);
  for (const auto& [id, name] : readers_heard_)
    if (!complete_readers_.count(id)) incomplete.push_back(name);
  return fmt::format("complete: {}; asked for replays, not complete: {}",
                     complete.empty() ? "none" : fmt::format("{}", fmt::join(complete, ", ")),
                     incomplete.empty() ? "none" : fmt::format("{}", fmt::join(incomplete, ", ")));
}

bool StreamWriter::wait_for_matched_readers(uint32_t count, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (data_.matched_readers() < count) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

void StreamWriter::publish_heartbeat() {
  msg::Heartbeat beat;
  beat.stream = options_.stream;
  beat.writer_id = writer_id_;
  beat.writer_name = options_.writer_name;
  beat.incarnation = incarnation_;
  beat.batches_published = batches_published_;
  beat.transitions_published = transitions_published_;
  // Every batch counted above was written; what the data writer still holds of them goes out
  // before the heartbeat that counts them, or a reader of a slow stream would ask for it as lost.
  data_.flush();
  {
    std::lock_guard lock(mutex_);
    beat.replay_floor = replay_floor();
    for (const auto& [id, name] : complete_readers_) beat.complete_readers.push_back(id);
    for (uint64_t seq : unavailable_) {
      if (!beat.unavailable.empty() && beat.unavailable.back().last + 1 == seq) beat.unavailable.back().last = seq;
      else beat.unavailable.push_back({seq, seq});
    }
  }
  beat.batches_resent = batches_resent_;
  beat.time_ns = steady_ns();
  heartbeat_.write(beat);
}

void StreamWriter::handle_feedback() {
  std::vector<msg::ReaderFeedback> feedback;
  feedback_.take(feedback);
  bool new_complete_reader = false;
  for (const auto& f : feedback) {
    if (f.writer_id != writer_id_) continue;  // another shard's reader traffic
    std::lock_guard lock(mutex_);
    readers_heard_.emplace(f.reader_id, f.reader_name);
    if (f.complete) {
      if (complete_readers_.emplace(f.reader_id, f.reader_name).second) {
        spdlog::debug("stream '{}': reader '{}' has all {} batches", options_.stream, f.reader_name, f.batches_received);
        readers_changed_.notify_all();
        new_complete_reader = true;
      }
      continue;
    }
    ++replay_requests_;
    const uint64_t published = batches_published_;
    for (const auto& range : f.missing) {
      const uint64_t first = std::max(range.first, replay_floor());
      const uint64_t last = std::min(range.last, published ? published - 1 : 0);
      for (uint64_t seq = first; published && seq <= last; ++seq) pending_resend_.insert(seq);
    }
  }
  // Acknowledge at once: the reader settles on it, and the writer may be about to exit.
  if (new_complete_reader) publish_heartbeat();
}

uint64_t StreamWriter::replay_floor() const { return options_.regenerate ? 0 : kept_floor_; }

void StreamWriter::resend_pending() {
  // A bounded share per round keeps heartbeats flowing during a large replay.
  for (int i = 0; i < 64; ++i) {
    msg::TransitionBatch copy;
    uint64_t seq = 0;
    Published made{};
    {
      std::lock_guard lock(mutex_);
      if (pending_resend_.empty()) return;
      seq = *pending_resend_.begin();
      pending_resend_.erase(pending_resend_.begin());
      if (seq >= kept_floor_ && seq - kept_floor_ < kept_.size()) {
        copy = kept_[seq - kept_floor_];
      } else if (options_.regenerate && seq < published_.size()) {
        made = published_[seq];
      } else {
        continue;
      }
    }
    if (copy.count == 0) {  // not kept: make it again from the source
      if (!options_.regenerate(made.first_index, made.count, copy)) {
        spdlog::error("stream '{}' writer '{}': cannot make batch {} again from its source", options_.stream,
                      options_.writer_name, seq);
        std::lock_guard lock(mutex_);
        unavailable_.insert(seq);
        continue;
      }
      copy.stream = options_.stream;
      copy.writer_id = writer_id_;
      copy.writer_name = options_.writer_name;
      copy.incarnation = incarnation_;
      copy.seq = seq;
      copy.first_index = made.first_index;
      copy.origin = options_.origin;
      copy.generator_id = options_.generator_id;
      copy.digest = payload_digest(copy);
      if (copy.digest != made.digest) {
        spdlog::error("stream '{}' writer '{}': batch {} made again differs from the one published (source changed?); "
                      "not resent", options_.stream, options_.writer_name, seq);
        std::lock_guard lock(mutex_);
        unavailable_.insert(seq);
        continue;
      }
    }
    copy.retransmission = true;
    data_.write(copy);
    ++batches_resent_;
  }
}

void StreamWriter::service_loop() {
  auto next_beat = std::chrono::steady_clock::now();
  auto next_repeat = next_beat + options_.control_repeat;
  while (!stop_) {
    try {
      const auto now = std::chrono::steady_clock::now();
      if (now >= next_beat) {
        publish_heartbeat();
        next_beat = now + options_.heartbeat_period;
      }
      if (now >= next_repeat) {
        repeat_control();
        next_repeat = now + options_.control_repeat;
      }
      feedback_.wait(10ms);
      handle_feedback();
      resend_pending();
    } catch (const std::exception& e) {
      spdlog::error("stream '{}' writer '{}': {}", options_.stream, options_.writer_name, e.what());
      std::this_thread::sleep_for(100ms);
    }
  }
}

// ================================ reader ==========================================

const char* to_string(WriterState state) {
  switch (state) {
    case WriterState::Receiving: return "receiving";
    case WriterState::Complete: return "complete";
    case WriterState::Aborted: return "aborted";
    case WriterState::Lost: return "lost";
    case WriterState::Superseded: return "superseded";
  }
  return "?";
}

StreamReader::StreamReader(Participant& participant, StreamReaderOptions options)
    : options_(std::move(options)), topics_(StreamTopics::of(options_.stream)), reader_id_(random_id()) {
  data_ = participant.reader<msg::TransitionBatch>(topics_.data, "stream_data");
  end_ = participant.reader<msg::EndOfStream>(topics_.end, "stream_control");
  description_reader_ = participant.reader<msg::DatasetDescription>(topics_.description, "stream_control");
  heartbeat_ = participant.reader<msg::Heartbeat>(topics_.heartbeat, "heartbeat");
  feedback_ = participant.writer<msg::ReaderFeedback>(topics_.feedback, "stream_feedback");
}

StreamReader::WriterTrack& StreamReader::track(uint64_t writer_id, const std::string& name, uint64_t incarnation) {
  auto [it, inserted] = writers_.try_emplace(writer_id);
  WriterTrack& w = it->second;
  if (!inserted) return w;
  w.report.writer_id = writer_id;
  w.report.writer_name = name;
  w.report.incarnation = incarnation;
  w.last_heard_ns = steady_ns();
  spdlog::debug("stream '{}': writer '{}' ({}, incarnation {}) appeared", options_.stream, name, hex(writer_id),
                incarnation);
  // One name, one stream: of two incarnations the newer (incarnation, then writer_id) carries it on.
  auto [newest, first] = newest_.try_emplace(name, writer_id);
  if (first) return w;
  WriterTrack& other = writers_.at(newest->second);
  const bool newer = std::pair(incarnation, writer_id) > std::pair(other.report.incarnation, other.report.writer_id);
  if (newer) {
    supersede(other, w);
    newest->second = writer_id;
  } else {
    supersede(w, other);
  }
  return w;
}

StreamReader::WriterTrack& StreamReader::current(WriterTrack& w) {
  WriterTrack* t = &w;
  while (t->report.superseded_by) t = &writers_.at(t->report.superseded_by);
  return *t;
}

void StreamReader::supersede(WriterTrack& older, WriterTrack& newer) {
  WriterReport& o = older.report;
  WriterReport& n = newer.report;
  spdlog::info("stream '{}': writer '{}' incarnation {} ({}) supersedes incarnation {} ({}), keeping its {} batches",
               options_.stream, n.writer_name, n.incarnation, hex(n.writer_id), o.incarnation, hex(o.writer_id),
               o.batches_received);
  // `newer` was made just now or is the name's newest: merge what each holds (the seqs are the name's).
  if (newer.have.size() < older.have.size()) {
    newer.have.resize(older.have.size(), 0);
    newer.digests.resize(older.have.size(), 0);
  }
  for (uint64_t seq = 0; seq < older.have.size(); ++seq) {
    if (!older.have[seq]) continue;
    if (newer.have[seq]) {
      ++n.duplicates;
      if (newer.digests[seq] != older.digests[seq]) ++n.conflicts;
      continue;
    }
    newer.have[seq] = 1;
    newer.digests[seq] = older.digests[seq];
    newer.digest_sum += older.digests[seq];
  }
  while (newer.prefix < newer.have.size() && newer.have[newer.prefix]) ++newer.prefix;
  newer.received_end = std::max(newer.received_end, older.received_end);
  n.inherited_batches += o.batches_received;  // its own and what it had inherited
  n.batches_received += o.batches_received;
  n.batches_accepted += o.batches_accepted;
  n.batches_rejected += o.batches_rejected;
  n.retransmissions += o.retransmissions;
  n.transitions_accepted += o.transitions_accepted;
  n.transitions_rejected += o.transitions_rejected;
  n.conflicts += o.conflicts;
  if (!older.conflict.empty() && newer.conflict.empty()) newer.conflict = older.conflict;
  o.batches_received = o.batches_accepted = o.batches_rejected = o.retransmissions = 0;
  o.transitions_accepted = o.transitions_rejected = o.inherited_batches = o.conflicts = 0;
  o.missing.clear();
  o.unrecoverable.clear();
  o.state = WriterState::Superseded;
  o.superseded_by = n.writer_id;
  older.have.clear();
  older.digests.clear();
  // Tracks that pointed to `older` now reach `newer` through it (current()).
}

size_t StreamReader::live_writers() const {
  size_t n = 0;
  for (const auto& [id, w] : writers_) n += w.report.state != WriterState::Superseded;
  return n;
}

void StreamReader::note_error(const std::string& message) {
  if (errors_.size() < options_.errors_kept) errors_.push_back(message);
  // Every rejection is counted; the log names the first ones and then thins out.
  ++rejections_logged_;
  if (rejections_logged_ <= 20 || rejections_logged_ % 1000 == 0)
    spdlog::error("{}{}", message, rejections_logged_ == 20 ? " (further rejections logged every 1000th)" : "");
}

BatchExpectation StreamReader::expectation() const {
  BatchExpectation e;
  e.stream = options_.stream;
  e.obs_dim = options_.obs_dim ? options_.obs_dim : (description_ ? description_->obs_dim : 0);
  e.action_dim = options_.action_dim ? options_.action_dim : (description_ ? description_->action_dim : 0);
  e.check_digest = options_.check_digest;
  e.check_finite = options_.check_finite;
  return e;
}

uint32_t StreamReader::expected_writers() const {
  if (options_.expected_writers) return options_.expected_writers;
  return description_ ? description_->writer_count : 0;
}

void StreamReader::accept(msg::TransitionBatch& batch, std::vector<msg::TransitionBatch>& out, size_t& accepted) {
  if (batch.stream != options_.stream || batch.writer_id == 0) {
    ++foreign_;
    note_error("stream '" + options_.stream + "': dropped a batch of stream '" + batch.stream + "' (writer " +
               hex(batch.writer_id) + ")");
    return;
  }
  WriterTrack& sender = track(batch.writer_id, batch.writer_name, batch.incarnation);
  const uint64_t now = steady_ns();
  sender.last_heard_ns = sender.last_data_ns = now;
  // A superseded incarnation's batches count for the name's newest (the same stream, checked by digest).
  WriterTrack& w = current(sender);
  w.last_data_ns = now;
  const uint64_t seq = batch.seq;
  constexpr uint64_t kMaxSeqJump = uint64_t{1} << 24;  // batches beyond what was seen: garbage, not a gap
  if (seq >= known_end(w) + kMaxSeqJump) {
    ++foreign_;
    note_error("stream '" + options_.stream + "' writer '" + w.report.writer_name + "' (" + hex(batch.writer_id) +
               "): dropped a batch with implausible seq " + std::to_string(seq));
    return;
  }
  if (seq < w.have.size() && w.have[seq]) {
    ++w.report.duplicates;
    if (w.digests[seq] != batch.digest) {
      ++w.report.conflicts;
      if (w.conflict.empty()) {
        w.conflict = fmt::format("batch {} from incarnation {} ({}) differs from the one received before (digest "
                                 "{} vs {}): its incarnations do not make the same stream",
                                 seq, batch.incarnation, hex(batch.writer_id), hex(batch.digest), hex(w.digests[seq]));
        note_error("stream '" + options_.stream + "' writer '" + w.report.writer_name + "': " + w.conflict);
      }
    }
    return;
  }
  if (seq >= w.have.size()) {
    const uint64_t size = std::max<uint64_t>(seq + 1, w.have.size() * 2);
    w.have.resize(size, 0);
    w.digests.resize(size, 0);
  }
  w.have[seq] = 1;
  w.digests[seq] = batch.digest;
  w.received_end = std::max(w.received_end, seq + 1);
  while (w.prefix < w.have.size() && w.have[w.prefix]) ++w.prefix;
  if (!batch.retransmission) w.next_live = std::max(w.next_live, seq + 1);
  else ++w.report.retransmissions;
  ++w.report.batches_received;
  w.digest_sum += batch.digest;
  if (!dims_known() && (first_held_ns_ == 0 || now - first_held_ns_ < ms_to_ns(options_.description_grace))) {
    if (first_held_ns_ == 0) first_held_ns_ = now;
    held_.push_back(std::move(batch));
    return;
  }
  deliver(w, batch, out, accepted);
}

bool StreamReader::dims_known() const {
  const BatchExpectation e = expectation();
  return e.obs_dim != 0 && e.action_dim != 0;
}

void StreamReader::release_held(std::vector<msg::TransitionBatch>& out, size_t& accepted, uint64_t now) {
  if (held_.empty()) return;
  if (!dims_known() && now - first_held_ns_ < ms_to_ns(options_.description_grace)) return;
  if (!dims_known()) {
    dims_unchecked_ = true;
    spdlog::warn("stream '{}': no description within {} ms of its first batch; taking {} batches with their "
                 "dimensions unchecked",
                 options_.stream, options_.description_grace.count(), held_.size());
  }
  for (auto& batch : held_)
    deliver(current(track(batch.writer_id, batch.writer_name, batch.incarnation)), batch, out, accepted);
  held_.clear();
}

void StreamReader::deliver(WriterTrack& w, msg::TransitionBatch& batch, std::vector<msg::TransitionBatch>& out,
                           size_t& accepted) {
  const uint64_t seq = batch.seq;
  if (!dims_known()) dims_unchecked_ = true;
  const std::string problem = validate_batch(batch, expectation());
  if (!problem.empty()) {
    ++w.report.batches_rejected;
    w.report.transitions_rejected += batch.count;
    note_error("stream '" + options_.stream + "' writer '" + w.report.writer_name + "' (" + hex(batch.writer_id) +
               ") batch " + std::to_string(seq) + " rejected: " + problem);
    return;
  }
  ++w.report.batches_accepted;
  w.report.transitions_accepted += batch.count;
  out.push_back(std::move(batch));
  ++accepted;
}

uint64_t StreamReader::known_end(const WriterTrack& w) const {
  if (w.end) return w.end->batch_count;
  return std::max<uint64_t>({w.next_live, w.published, w.received_end});
}

std::vector<msg::SeqRange> StreamReader::missing_ranges(const WriterTrack& w, uint64_t end) const {
  std::vector<msg::SeqRange> ranges;
  uint64_t seq = w.prefix;
  while (seq < end) {
    if (seq < w.have.size() && w.have[seq]) {
      ++seq;
      continue;
    }
    const uint64_t first = seq;
    while (seq < end && !(seq < w.have.size() && w.have[seq])) ++seq;
    ranges.push_back({first, seq - 1});
  }
  return ranges;
}

void StreamReader::send_feedback(WriterTrack& w, std::vector<msg::SeqRange> missing, bool complete) {
  msg::ReaderFeedback f;
  f.stream = options_.stream;
  f.writer_id = w.report.writer_id;
  f.reader_id = reader_id_;
  f.reader_name = options_.reader_name;
  constexpr size_t kMaxRanges = 256;  // the rest goes in the next request
  if (missing.size() > kMaxRanges) missing.resize(kMaxRanges);
  f.missing = std::move(missing);
  f.complete = complete;
  f.batches_received = w.report.batches_received;
  f.batches_rejected = w.report.batches_rejected;
  f.batches_repaired = w.report.retransmissions;
  feedback_.write(f);
}

void StreamReader::update_states(uint64_t now) {
  if (!held_.empty()) return;  // their counts are not in yet; they wait description_grace at most
  for (auto& [id, w] : writers_) {
    WriterReport& r = w.report;
    if (r.state == WriterState::Complete) {
      // Say it again until the writer's heartbeat acknowledges it: the first
      // notice may have gone out before the writer's feedback reader matched.
      if (!w.completion_acknowledged && now - w.last_complete_notice_ns > 200000000ull &&
          now - w.last_heard_ns < ms_to_ns(options_.writer_timeout)) {
        send_feedback(w, {}, true);
        w.last_complete_notice_ns = now;
      }
      continue;
    }
    if (r.state == WriterState::Lost || r.state == WriterState::Aborted || r.state == WriterState::Superseded)
      continue;
    if (!w.conflict.empty()) {
      r.state = WriterState::Aborted;
      r.end_reason = w.conflict;
      continue;
    }

    const uint64_t end = known_end(w);
    std::vector<msg::SeqRange> missing = missing_ranges(w, end);
    // Split off what the writer no longer keeps or said it cannot send.
    r.unrecoverable.clear();
    std::vector<msg::SeqRange> recoverable;
    for (const auto& range : missing) {
      if (range.first < w.replay_floor) r.unrecoverable.push_back({range.first, std::min(range.last, w.replay_floor - 1)});
      if (range.last >= w.replay_floor) recoverable.push_back({std::max(range.first, w.replay_floor), range.last});
    }
    if (!w.unavailable.empty()) {
      std::vector<msg::SeqRange> kept;
      for (const auto& range : recoverable) {
        uint64_t seq = range.first;
        while (seq <= range.last) {  // cut the range at the writer's unavailable seqs
          const auto gone = std::find_if(w.unavailable.begin(), w.unavailable.end(),
                                         [&](const msg::SeqRange& u) { return u.first <= seq && seq <= u.last; });
          uint64_t end = seq;
          if (gone != w.unavailable.end()) {
            end = std::min(range.last, gone->last);
            r.unrecoverable.push_back({seq, end});
          } else {
            while (end < range.last &&
                   std::none_of(w.unavailable.begin(), w.unavailable.end(),
                                [&](const msg::SeqRange& u) { return u.first <= end + 1 && end + 1 <= u.last; }))
              ++end;
            kept.push_back({seq, end});
          }
          seq = end + 1;
        }
      }
      recoverable = std::move(kept);
    }
    r.missing = missing;
    // What the end record says is known as soon as it is here, whatever comes of the writer.
    if (w.end) {
      r.expected_batches = w.end->batch_count;
      r.expected_transitions = w.end->transition_count;
      r.end_reason = w.end->reason;
    }

    // A writer that published a description is complete only once it is here
    // too: a late description is repeated by the writer, a lost one is waited for.
    const bool description_pending = w.end && w.end->described && !description_;
    if (w.end && recoverable.empty() && !description_pending) {
      if (!r.unrecoverable.empty() || w.end->status == msg::StreamStatus::Aborted) {
        // Its stage restarts: the next incarnation supersedes it, or it is aborted once silent.
        if (w.end->restartable && now - w.last_heard_ns <= ms_to_ns(options_.writer_timeout)) continue;
        r.state = WriterState::Aborted;
        note_error(fmt::format("stream '{}' writer '{}': ended incomplete ({}): {} batches received of {}{}",
                               options_.stream, r.writer_name,
                               w.end->status == msg::StreamStatus::Aborted
                                   ? "writer aborted: " + w.end->reason
                                   : "batches the writer no longer keeps or cannot make again",
                               r.batches_received, w.end->batch_count, describe_ranges(r.unrecoverable)));
        continue;
      }
      r.digest_ok = w.digest_sum == w.end->stream_digest &&
                    r.transitions_accepted + r.transitions_rejected == w.end->transition_count;
      if (!r.digest_ok)
        note_error("stream '" + options_.stream + "' writer '" + r.writer_name +
                   "': all batches received but the stream digest or transition count differs from the end record");
      r.state = WriterState::Complete;
      send_feedback(w, {}, true);
      w.last_complete_notice_ns = now;
      spdlog::debug("stream '{}' writer '{}': complete, {} batches ({} repaired)", options_.stream, r.writer_name,
                    r.batches_received, r.retransmissions);
      continue;
    }

    if (now - w.last_heard_ns > ms_to_ns(options_.writer_timeout)) {
      r.state = WriterState::Lost;
      note_error(fmt::format("stream '{}' writer '{}': silent for {} ms, lost after {} batches{}{}; stream incomplete",
                             options_.stream, r.writer_name, options_.writer_timeout.count(), r.batches_received,
                             w.end ? fmt::format(" of the {} its end record counts", w.end->batch_count) : "",
                             describe_ranges(missing)));
      continue;
    }

    // Gaps below the live edge are losses (DDS delivers a writer's samples in
    // order); a tail beyond it may still be in flight, so give it a moment.
    std::vector<msg::SeqRange> request;
    for (const auto& range : recoverable) {
      if (range.last < w.next_live || now - w.last_data_ns > ms_to_ns(options_.tail_grace)) request.push_back(range);
    }
    if (!request.empty() && now - w.last_request_ns > ms_to_ns(options_.repair_timeout)) {
      uint64_t batches = 0;
      for (const auto& range : request) batches += range.last - range.first + 1;
      spdlog::info("stream '{}' writer '{}': asking again for {} batches in {} ranges (first {}..{})", options_.stream,
                   r.writer_name, batches, request.size(), request.front().first, request.front().last);
      send_feedback(w, std::move(request), false);
      w.last_request_ns = now;
      ++r.replay_requests;
    }
  }
}

size_t StreamReader::poll(std::vector<msg::TransitionBatch>& out, std::chrono::milliseconds timeout) {
  size_t accepted = 0;
  if (streaming_ && options_.gather.count() > 0) {
    std::this_thread::sleep_for(options_.gather);
  } else {
    data_.wait(timeout);
  }
  // The control topics first, so a description that came with the data checks that data.
  std::vector<msg::DatasetDescription> descriptions;
  description_reader_.take(descriptions);
  for (auto& d : descriptions) {
    if (d.stream == options_.stream) description_ = std::move(d);
  }
  std::vector<msg::Heartbeat> beats;
  heartbeat_.take(beats);
  for (const auto& b : beats) {
    if (b.stream != options_.stream) continue;
    WriterTrack& w = track(b.writer_id, b.writer_name, b.incarnation);
    w.last_heard_ns = steady_ns();
    w.published = std::max(w.published, b.batches_published);
    w.replay_floor = b.replay_floor;
    w.unavailable = b.unavailable;
    if (std::find(b.complete_readers.begin(), b.complete_readers.end(), reader_id_) != b.complete_readers.end())
      w.completion_acknowledged = true;
  }
  std::vector<msg::EndOfStream> ends;
  end_.take(ends);
  for (auto& e : ends) {
    if (e.stream != options_.stream) continue;
    WriterTrack& w = track(e.writer_id, e.writer_name, e.incarnation);
    w.last_heard_ns = steady_ns();
    w.end = std::move(e);
  }
  incoming_.clear();
  data_.take(incoming_, options_.max_take);
  streaming_ = !incoming_.empty();
  for (auto& batch : incoming_) accept(batch, out, accepted);
  release_held(out, accepted, steady_ns());

  const uint64_t now = steady_ns();
  if (now - last_check_ns_ > 20000000ull) {  // accounting every 20 ms, not every sample
    update_states(now);
    last_check_ns_ = now;
  }
  return accepted;
}

bool StreamReader::settle(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::vector<msg::TransitionBatch> late;  // duplicates at most, once done
  for (;;) {
    bool all = true;
    const uint64_t now = steady_ns();
    for (const auto& [id, w] : writers_) {
      const bool alive = now - w.last_heard_ns < ms_to_ns(options_.writer_timeout);
      if (w.report.state == WriterState::Complete && !w.completion_acknowledged && alive) all = false;
    }
    if (all) return true;
    // A writer that has left can neither be waiting for this reader's notice nor acknowledge it: its
    // acknowledging heartbeats are best-effort, and a late joiner can have the whole stream (kept for
    // it) before its heartbeat subscription matched. Once no writer of the stream is matched, the
    // wait would last until writer_timeout for nothing.
    if (data_.matched_writers() == 0) return true;
    if (std::chrono::steady_clock::now() > deadline) return false;
    poll(late, 50ms);
  }
}

bool StreamReader::complete() const {
  const uint32_t expected = expected_writers();
  if (writers_.empty() || live_writers() < expected) return false;
  for (const auto& [id, w] : writers_)
    if (w.report.state != WriterState::Superseded && (w.report.state != WriterState::Complete || !w.report.digest_ok))
      return false;
  return true;
}

bool StreamReader::done() const {
  if (writers_.empty()) return false;
  for (const auto& [id, w] : writers_)
    if (w.report.state == WriterState::Receiving) return false;
  const uint32_t expected = expected_writers();
  if (live_writers() >= expected) return true;
  // Fewer writers than expected: give the others writer_timeout to show up.
  uint64_t last = 0;
  for (const auto& [id, w] : writers_) last = std::max(last, w.last_heard_ns);
  return steady_ns() - last > ms_to_ns(options_.writer_timeout);
}

StreamReport StreamReader::report() const {
  StreamReport r;
  r.stream = options_.stream;
  r.complete = complete();
  r.done = done();
  r.expected_writers = expected_writers();
  for (const auto& [id, w] : writers_) {
    r.writers.push_back(w.report);
    r.superseded += w.report.state == WriterState::Superseded;
    r.batches_accepted += w.report.batches_accepted;
    r.batches_rejected += w.report.batches_rejected;
    r.transitions_accepted += w.report.transitions_accepted;
    r.transitions_rejected += w.report.transitions_rejected;
  }
  r.foreign = foreign_;
  r.batches_held = held_.size();
  r.dims_unchecked = dims_unchecked_;
  r.errors = errors_;
  return r;
}

nlohmann::json StreamReport::to_json() const {
  nlohmann::json j;
  j["stream"] = stream;
  j["complete"] = complete;
  j["done"] = done;
  j["expected_writers"] = expected_writers;
  j["batches_accepted"] = batches_accepted;
  j["batches_rejected"] = batches_rejected;
  j["transitions_accepted"] = transitions_accepted;
  j["transitions_rejected"] = transitions_rejected;
  j["superseded"] = superseded;
  j["foreign"] = foreign;
  j["batches_held"] = batches_held;
  j["dims_unchecked"] = dims_unchecked;
  j["errors"] = errors;
  auto ranges = [](const std::vector<msg::SeqRange>& rs) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& x : rs) a.push_back({x.first, x.last});
    return a;
  };
  nlohmann::json ws = nlohmann::json::array();
  for (const auto& w : writers) {
    nlohmann::json x;
    x["writer_id"] = hex(w.writer_id);
    x["writer_name"] = w.writer_name;
    x["incarnation"] = w.incarnation;
    x["state"] = to_string(w.state);
    x["superseded_by"] = w.superseded_by ? nlohmann::json(hex(w.superseded_by)) : nlohmann::json();
    x["inherited_batches"] = w.inherited_batches;
    x["conflicts"] = w.conflicts;
    x["batches_received"] = w.batches_received;
    x["batches_accepted"] = w.batches_accepted;
    x["batches_rejected"] = w.batches_rejected;
    x["duplicates"] = w.duplicates;
    x["retransmissions"] = w.retransmissions;
    x["transitions_accepted"] = w.transitions_accepted;
    x["transitions_rejected"] = w.transitions_rejected;
    x["replay_requests"] = w.replay_requests;
    x["expected_batches"] = w.expected_batches ? nlohmann::json(*w.expected_batches) : nlohmann::json();
    x["expected_transitions"] = w.expected_transitions ? nlohmann::json(*w.expected_transitions) : nlohmann::json();
    x["digest_ok"] = w.digest_ok;
    x["end_reason"] = w.end_reason;
    x["missing"] = ranges(w.missing);
    x["unrecoverable"] = ranges(w.unrecoverable);
    ws.push_back(x);
  }
  j["writers"] = ws;
  return j;
}

std::string StreamReport::summary() const {
  std::ostringstream s;
  s << "stream '" << stream << "': " << (complete ? "complete" : done ? "INCOMPLETE" : "receiving") << ", "
    << writers.size() - superseded << " writer(s), " << transitions_accepted << " transitions accepted in " << batches_accepted
    << " batches, " << batches_rejected << " batches rejected";
  uint64_t repaired = 0;
  for (const auto& w : writers) repaired += w.retransmissions;
  if (repaired) s << ", " << repaired << " batches repaired by replay";
  if (superseded) s << ", " << superseded << " superseded incarnation(s)";
  if (batches_held) s << ", " << batches_held << " batches waiting for the description";
  if (dims_unchecked) s << ", dimensions unchecked (no description)";
  for (const auto& w : writers) {
    if ((w.state == WriterState::Complete && w.digest_ok) || w.state == WriterState::Superseded) continue;
    s << "; writer '" << w.writer_name << "' " << to_string(w.state);
    if (!w.missing.empty()) {
      uint64_t n = 0;
      for (const auto& m : w.missing) n += m.last - m.first + 1;
      s << ", missing " << n << " batches from " << w.missing.front().first;
    }
    if (w.state == WriterState::Complete && !w.digest_ok) s << ", DIGEST MISMATCH";
  }
  return s.str();
}

bool settle_all(const std::vector<std::unique_ptr<StreamReader>>& readers, const std::atomic<bool>* stop) {
  std::chrono::milliseconds longest{0};
  for (const auto& r : readers) longest = std::max(longest, r->writer_timeout());
  const auto deadline = std::chrono::steady_clock::now() + longest + std::chrono::seconds(5);
  std::vector<bool> settled(readers.size(), false);
  for (size_t s = 0; s < readers.size(); ++s) settled[s] = !readers[s]->done();  // nothing to acknowledge
  while (std::find(settled.begin(), settled.end(), false) != settled.end()) {
    if (std::chrono::steady_clock::now() > deadline || (stop && *stop)) return false;
    for (size_t s = 0; s < readers.size(); ++s)
      if (!settled[s]) settled[s] = readers[s]->settle(std::chrono::milliseconds(20));
  }
  return true;
}

}  // namespace hipode::bus
