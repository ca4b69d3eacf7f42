#include "record/recorder_stage.hpp"

#include <spdlog/spdlog.h>

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <utility>

#include "bus/dims_check.hpp"
#include "bus/status.hpp"
#include "bus/stream.hpp"
#include "data/d4rl_hdf5.hpp"
#include "data/row_provenance.hpp"
#include "streaming/dataset_stream.hpp"

namespace hipode::record {
namespace {

using namespace std::chrono_literals;

std::string join_floats(const std::vector<float>& values) {
  std::string out;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) out += ',';
    out += fmt::format("{:.9g}", values[i]);
  }
  return out;
}

// Accepted batches of one stream, ordered by (writer name, seq): a writer's seqs are its name's, whichever
// incarnation sent them (docs/bus.md), so a restarted shard's rows land where they would have.
using BatchKey = std::pair<std::string, uint64_t>;

}  // namespace

std::string RecorderStageConfig::resolve() const {
  std::set<std::string> seen;
  for (const auto& s : streams)
    if (!seen.insert(s).second) return "--stream '" + s + "' given twice";
  if (streams.empty()) return "no --stream to record";
  if (out.empty()) return "no --out file to write";
  return "";
}

RecorderStage::RecorderStage(RecorderStageConfig config, bus::Participant& participant)
    : config_(std::move(config)), participant_(participant) {}

RecorderStageResult RecorderStage::run(const std::atomic<bool>& stop, const std::function<void()>& on_ready) {
  // The names of hipode-record's options, so the steps below read as the options say.
  const std::vector<std::string>& streams = config_.streams;
  const std::string &out = config_.out, &name = config_.name;
  const uint32_t writers = config_.writers, obs_dim = config_.obs_dim, action_dim = config_.action_dim;
  const double timeout_s = config_.timeout_s, writer_timeout_s = config_.writer_timeout_s,
               description_grace_s = config_.description_grace_s;
  RecorderStageResult result;
  std::unique_ptr<bus::StatusPublisher> status;
  try {
    status = std::make_unique<bus::StatusPublisher>(participant_, name, "consumer");
    status->set_streams(streams, {});
    std::vector<std::unique_ptr<bus::StreamReader>> readers;
    for (const auto& s : streams) {
      bus::StreamReaderOptions options;
      options.stream = s;
      options.reader_name = name;
      options.obs_dim = obs_dim;
      options.action_dim = action_dim;
      options.expected_writers = writers;
      options.writer_timeout = std::chrono::milliseconds(int64_t(writer_timeout_s * 1000));
      readers.push_back(std::make_unique<bus::StreamReader>(participant_, options));
    }
    spdlog::info("recording stream(s) {} to {} ({})", fmt::join(streams, ", "), out, participant_.config().describe());
    if (on_ready) on_ready();

    std::vector<std::map<BatchKey, msg::TransitionBatch>> received(streams.size());
    std::vector<msg::TransitionBatch> batches;
    uint64_t transitions = 0, bytes = 0;
    std::optional<std::chrono::steady_clock::time_point> first, last;
    const auto start = std::chrono::steady_clock::now();
    auto next_report = start + 2s, next_status = start;
    bool timed_out = false;
    // The description travels on its own topic and can arrive after the last batch; it may
    // also name more writers than seen so far. So a done stream without one waits a little.
    const auto description_grace = std::chrono::milliseconds(int64_t(description_grace_s * 1000));
    std::vector<std::optional<std::chrono::steady_clock::time_point>> done_since(readers.size());
    auto all_done = [&] {
      bool all = true;
      const auto now = std::chrono::steady_clock::now();
      for (size_t s = 0; s < readers.size(); ++s) {
        if (!readers[s]->done()) {
          done_since[s].reset();
          all = false;
          continue;
        }
        if (!done_since[s]) done_since[s] = now;
        if (!readers[s]->description() && now - *done_since[s] < description_grace) all = false;
      }
      return all;
    };
    bool interrupted = false;
    while (!all_done()) {
      if (stop) {
        interrupted = true;
        spdlog::warn("interrupted; writing what arrived");
        break;
      }
      for (size_t s = 0; s < readers.size(); ++s) {
        batches.clear();
        readers[s]->poll(batches, std::chrono::milliseconds(readers.size() > 1 ? 10 : 50));
        if (!batches.empty()) {
          last = std::chrono::steady_clock::now();
          if (!first) first = last;
        }
        for (auto& b : batches) {
          transitions += b.count;
          bytes += b.payload_bytes();
          BatchKey key{b.writer_name, b.seq};
          received[s].emplace(std::move(key), std::move(b));
        }
      }
      const auto now = std::chrono::steady_clock::now();
      if (now >= next_status) {  // the status goes out 4 times a second at most: build its text only then
        status->running(fmt::format("recording {}: {} transitions", fmt::join(streams, ", "), transitions), transitions, 0);
        next_status = now + 250ms;
      }
      if (now > next_report) {
        for (const auto& r : readers) spdlog::info("{}", r->report().summary());
        next_report += 2s;
      }
      if (now - start > std::chrono::milliseconds(int64_t(timeout_s * 1000))) {
        timed_out = true;
        spdlog::error("gave up after {} s (--timeout); writing what arrived", timeout_s);
        break;
      }
    }
    if (!timed_out && !interrupted) {
      // Tell every writer it may stop (it lingers until then).
      if (!bus::settle_all(readers)) spdlog::warn("not every writer acknowledged this reader's completion");
    }
    const double seconds = first ? std::chrono::duration<double>(*last - *first).count() : 0.0;

    // Dimensions of the file: the first description, else the first batch.
    std::optional<std::pair<uint32_t, uint32_t>> dims;
    for (size_t s = 0; s < readers.size() && !dims; ++s)
      if (auto d = readers[s]->description()) dims = {d->obs_dim, d->action_dim};
    for (size_t s = 0; s < readers.size() && !dims; ++s)
      if (!received[s].empty()) dims = {received[s].begin()->second.obs_dim, received[s].begin()->second.action_dim};

    // Every stream must have the file's dims: a batch of others is not recorded, and counts as
    // rejected in its stream's report (named with its seq).
    bus::DimsCheck dims_check(streams, "the file's");
    std::vector<std::vector<bool>> admitted(readers.size());
    if (dims)
      for (size_t s = 0; s < readers.size(); ++s)
        for (const auto& [key, b] : received[s]) admitted[s].push_back(dims_check.admit(s, b, dims->first, dims->second));
    bool ok = !timed_out && !interrupted;
    std::vector<bus::StreamReport> reports;
    for (size_t s = 0; s < readers.size(); ++s) {
      reports.push_back(dims_check.adjust(s, readers[s]->report()));
      spdlog::info("{}", reports.back().summary());
      if (!reports.back().complete || reports.back().batches_rejected) ok = false;
    }

    uint64_t rows = 0, skipped = 0, episodes_cut = 0;
    const auto write_start = std::chrono::steady_clock::now();
    nlohmann::json stream_notes = nlohmann::json::array();
    if (!dims) {
      spdlog::error("nothing arrived on stream(s) {} and no description: {} not written", fmt::join(streams, ", "), out);
      ok = false;
    } else {
      const data::DatasetShape shape{dims->first, dims->second, 0, 0};
      data::D4rlWriter writer(out, shape);
      data::RowProvenance provenance;
      data::Dataset chunk(shape);
      int32_t writer_index = -1;
      for (size_t s = 0; s < streams.size(); ++s) {
        const auto description = readers[s]->description();
        const std::string prefix = "streams/" + streams[s] + "/";
        uint64_t stream_rows = 0;
        if (description) {
          writer.set_metadata(prefix + "task", description->task);
          writer.set_metadata(prefix + "dataset", description->dataset);
          writer.set_metadata(prefix + "source", description->source);
          writer.set_metadata(prefix + "transition_count", int64_t(description->transition_count));
          writer.set_metadata(prefix + "episode_count", int64_t(description->episode_count));
          writer.set_metadata(prefix + "writer_count", int64_t(description->writer_count));
          writer.set_metadata(prefix + "obs_mean", join_floats(description->obs_mean));
          writer.set_metadata(prefix + "obs_std", join_floats(description->obs_std));
          writer.set_metadata(prefix + "reward_mean", double(description->reward_mean));
          writer.set_metadata(prefix + "reward_std", double(description->reward_std));
        }
        writer.set_metadata(prefix + "complete", int64_t(reports[s].complete ? 1 : 0));
        writer.set_metadata(prefix + "batches_rejected", int64_t(reports[s].batches_rejected));
        if (!description && !received[s].empty())
          spdlog::warn("stream '{}': no description arrived; the file has no task or statistics for it", streams[s]);
        std::string current_writer;
        size_t batch_index = 0;
        for (const auto& [key, b] : received[s]) {
          if (!admitted[s][batch_index++]) {
            skipped += b.count;
            continue;
          }
          if (key.first != current_writer || writer_index < 0) {
            current_writer = key.first;
            ++writer_index;
            const std::string w = "writers/" + std::to_string(writer_index) + "/";
            writer.set_metadata(w + "name", b.writer_name);
            writer.set_metadata(w + "stream", streams[s]);
            writer.set_metadata(w + "origin", std::string(msg::to_string(b.origin)));
            writer.set_metadata(w + "generator_id", b.generator_id);
            for (const auto& wr : reports[s].writers)
              if (wr.writer_name == b.writer_name && wr.state != bus::WriterState::Superseded)
                writer.set_metadata(w + "state", std::string(bus::to_string(wr.state)));
          }
          // An episode cut off where one writer's rows end and the next's begin (a shard's last episode,
          // cut by the end of its source file) is flagged a timeout, so no reader pairs it with the row
          // after it (D4RL's qlearning_dataset would).
          if (chunk.size() > 0 && b.count > 0) {
            const size_t last = chunk.size() - 1;
            const bool next_is_other_episode =
                provenance.writer.back() != writer_index || provenance.episode_id.back() != b.episode_ids[0];
            if (next_is_other_episode && !chunk.terminals[last] && !chunk.timeouts[last]) {
              chunk.timeouts[last] = 1;
              ++episodes_cut;
            }
          }
          streaming::append_batch(b, chunk);
          for (uint32_t i = 0; i < b.count; ++i) {
            provenance.origin.push_back(static_cast<int8_t>(b.origin));
            provenance.episode_id.push_back(b.episode_ids[i]);
            provenance.step_id.push_back(b.step_ids[i]);
            provenance.writer.push_back(writer_index);
          }
          stream_rows += b.count;
          if (chunk.size() >= 65536) {  // the last row stays: the next batch may have to flag it
            writer.append(chunk.slice(0, chunk.size() - 1));
            chunk = chunk.slice(chunk.size() - 1, chunk.size());
          }
        }
        // A count of 0 means the writers do not know the total (e.g. augmenter shards).
        if (description && reports[s].complete && description->transition_count && stream_rows != description->transition_count) {
          spdlog::warn("stream '{}': recorded {} transitions, its description says {} (writers: {})", streams[s],
                       stream_rows, description->transition_count, description->writer_count);
        }
        stream_notes.push_back({{"stream", streams[s]}, {"rows", stream_rows},
                                {"description_transitions", description ? int64_t(description->transition_count) : -1}});
        rows += stream_rows;
      }
      if (chunk.size()) writer.append(chunk);
      // Top level: what a producer re-publishing this file reads.
      for (size_t s = 0; s < readers.size(); ++s)
        if (auto d = readers[s]->description()) {
          writer.set_metadata("task", d->task);
          writer.set_metadata("dataset", d->dataset);
          break;
        }
      writer.set_metadata("source", std::string("hipode-record"));
      writer.set_metadata("record/streams", fmt::format("{}", fmt::join(streams, ",")));
      writer.set_metadata("record/complete", int64_t(ok ? 1 : 0));
      writer.set_metadata("record/episodes_cut", int64_t(episodes_cut));
      if (episodes_cut)
        spdlog::info("{} episodes ended unflagged where another writer's rows begin: flagged as timeouts", episodes_cut);
      writer.close();
      data::write_row_provenance(out, provenance);
      if (skipped) ok = false;
      spdlog::info("wrote {} rows to {} in {:.2f} s", rows, out,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count());
    }

    if (!ok) {
      for (const auto& r : reports)
        if (!r.complete || r.batches_rejected) spdlog::error("stream '{}' not fully recorded: {}", r.stream, r.to_json().dump());
    }
    {
      nlohmann::json j{{"out", out},
                       {"rows", rows},
                       {"rows_not_recorded", skipped},
                       {"episodes_cut", episodes_cut},
                       {"vendor", std::string(bus::to_string(participant_.vendor()))},
                       {"timed_out", timed_out},
                       {"interrupted", interrupted},
                       {"ok", ok},
                       {"seconds_first_to_last", seconds},
                       {"write_seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count()},
                       {"transitions_received", transitions},
                       {"transitions_per_s", seconds > 0 ? transitions / seconds : 0.0},
                       {"megabytes_per_s", seconds > 0 ? bytes / seconds / 1e6 : 0.0},
                       {"stream_rows", stream_notes}};
      j["streams"] = nlohmann::json::array();
      for (const auto& r : reports) j["streams"].push_back(r.to_json());
      result.report = std::move(j);
    }
    result.exit_code = ok ? 0 : 1;
    if (ok)
      status->done(fmt::format("wrote {} rows to {}", rows, out), transitions, rows);
    else
      status->update(msg::ComponentState::Failed, fmt::format("wrote {} rows to {}; not every stream complete", rows, out),
                    transitions, rows, true);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    if (status) status->failed(e.what());
    result = {2, {}};
  }
  return result;
}

}  // namespace hipode::record
