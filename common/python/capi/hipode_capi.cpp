// The C ABI of hipode_capi.h over common/bus: each handle owns its C++ object; every entry point
// catches what the C++ side throws and turns it into -1/NULL and hipode_last_error().
#include "hipode_capi.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <span>
#include <deque>
#include <exception>
#include <map>
#include <optional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bus/bus.hpp"
#include "bus/pattern.hpp"
#include "bus/status.hpp"
#include "bus/stream.hpp"
#include "nn/learners/evaluation_seed.hpp"
#include "stats/statistics.hpp"
#include "tasks/task.hpp"

using namespace hipode;

struct hipode_participant {
  std::unique_ptr<bus::Participant> participant;
  // hipode_learner_report's writer, made on the first report (a writer per report would lose the
  // samples written before it matched); declared after the participant, so destroyed before it.
  bus::Writer<msg::LearnerReport> reports;
  std::optional<msg::LearnerReport> last_report;
  uint32_t matched_at_last_report = 0;
  // A Python learner's last report is often written just before it exits: as hipode-learn's, it
  // waits for the pipeline's report readers (HIPODE_REPORT_READERS) and reaches late ones.
  ~hipode_participant() {
    if (!reports || !last_report) return;
    try {
      bus::deliver_last_word(reports, *last_report, matched_at_last_report,
                             bus::readers_from_environment("HIPODE_REPORT_READERS"), std::chrono::seconds(10),
                             std::chrono::seconds(2));
    } catch (const std::exception&) {  // a destructor: the report was written once already
    }
  }
};

struct hipode_reader {
  std::unique_ptr<bus::StreamReader> reader;
  std::deque<msg::TransitionBatch> waiting;  // accepted, not yet taken
  size_t taken_of_front = 0;                 // rows of waiting.front() already taken
  int64_t waiting_rows = 0;
  std::vector<std::string> writer_names;     // writer_index -> name
  std::map<std::string, int32_t> writer_index;
  std::string report;                        // the last hipode_reader_report
};

struct hipode_writer {
  std::unique_ptr<bus::StreamWriter> writer;
  uint32_t obs_dim = 0, action_dim = 0;
};

struct hipode_status {
  std::unique_ptr<bus::StatusPublisher> status;
};

struct hipode_episode {
  std::shared_ptr<const tasks::Task> task;
  std::unique_ptr<tasks::Episode> episode;
  bool ready = false;  // reset and not done
};

namespace {

thread_local std::string last_error;

int fail(const std::string& what) {
  last_error = what;
  return -1;
}

// Runs f, turning an exception into the error; `failed` is what the function returns then.
template <class F, class R>
R guarded(const char* function, R failed, F&& f) {
  try {
    last_error.clear();
    return f();
  } catch (const std::exception& e) {
    last_error = std::string(function) + ": " + e.what();
  } catch (...) {
    last_error = std::string(function) + ": unknown error";
  }
  return failed;
}

std::string text(const char* s) { return s ? s : ""; }

std::vector<std::string> split_names(const char* csv) {
  std::vector<std::string> names;
  std::stringstream in(text(csv));
  for (std::string name; std::getline(in, name, ',');)
    if (!name.empty()) names.push_back(name);
  return names;
}

}  // namespace

extern "C" {

int hipode_capi_version(void) { return HIPODE_CAPI_VERSION; }
const char* hipode_last_error(void) { return last_error.c_str(); }

hipode_participant* hipode_participant_new(const char* vendor, uint32_t domain, const char* network, const char* qos_dir,
                                           const char* name) {
  return guarded("hipode_participant_new", static_cast<hipode_participant*>(nullptr), [&] {
    bus::BusConfig config = bus::BusConfig::from_environment();
    const auto v = bus::parse_vendor(text(vendor));
    if (!v || *v == bus::Vendor::InProcess)
      throw bus::BusError("vendor '" + text(vendor) + "' is neither fastdds nor cyclone");
    config.vendor = *v;
    config.domain_id = domain;
    if (!text(network).empty()) config.network = bus::parse_network(text(network));
    if (!text(qos_dir).empty()) config.qos_dir = text(qos_dir);
    if (!text(name).empty()) config.participant_name = text(name);
    auto p = std::make_unique<hipode_participant>();
    p->participant = bus::make_participant(config);
    return p.release();
  });
}

void hipode_participant_free(hipode_participant* participant) { delete participant; }

// ---- readers ---------------------------------------------------------------------------------

hipode_reader* hipode_reader_new(hipode_participant* participant, const char* stream, const char* reader_name,
                                 uint32_t obs_dim, uint32_t action_dim, uint32_t expected_writers,
                                 double writer_timeout_s) {
  return guarded("hipode_reader_new", static_cast<hipode_reader*>(nullptr), [&] {
    if (!participant) throw std::invalid_argument("no participant");
    bus::StreamReaderOptions options;
    options.stream = text(stream);
    options.reader_name = text(reader_name).empty() ? "python" : text(reader_name);
    options.obs_dim = obs_dim;
    options.action_dim = action_dim;
    options.expected_writers = expected_writers;
    if (writer_timeout_s > 0) options.writer_timeout = std::chrono::milliseconds(int64_t(writer_timeout_s * 1000));
    auto r = std::make_unique<hipode_reader>();
    r->reader = std::make_unique<bus::StreamReader>(*participant->participant, options);
    return r.release();
  });
}

void hipode_reader_free(hipode_reader* reader) { delete reader; }

int64_t hipode_reader_poll(hipode_reader* reader, int32_t timeout_ms) {
  return guarded("hipode_reader_poll", int64_t(-1), [&] {
    std::vector<msg::TransitionBatch> batches;
    reader->reader->poll(batches, std::chrono::milliseconds(std::max(timeout_ms, 0)));
    for (auto& b : batches) {
      if (!reader->writer_index.count(b.writer_name)) {
        reader->writer_index[b.writer_name] = int32_t(reader->writer_names.size());
        reader->writer_names.push_back(b.writer_name);
      }
      reader->waiting_rows += b.count;
      reader->waiting.push_back(std::move(b));
    }
    return reader->waiting_rows;
  });
}

uint32_t hipode_reader_obs_dim(const hipode_reader* reader) {
  return reader && !reader->waiting.empty() ? reader->waiting.front().obs_dim : 0;
}
uint32_t hipode_reader_action_dim(const hipode_reader* reader) {
  return reader && !reader->waiting.empty() ? reader->waiting.front().action_dim : 0;
}

int64_t hipode_reader_take(hipode_reader* reader, int64_t max, float* obs, float* actions, float* rewards,
                           float* next_obs, uint8_t* terminals, uint8_t* timeouts, int64_t* episode_ids,
                           int32_t* step_ids, uint8_t* origins, int32_t* writer_index) {
  return guarded("hipode_reader_take", int64_t(-1), [&] {
    int64_t rows = 0;
    // One call hands out rows of one shape: a stream's batches all have its dims (the reader checks).
    const uint32_t od = hipode_reader_obs_dim(reader), ad = hipode_reader_action_dim(reader);
    while (rows < max && !reader->waiting.empty()) {
      const msg::TransitionBatch& b = reader->waiting.front();
      if (b.obs_dim != od || b.action_dim != ad) break;
      const size_t from = reader->taken_of_front, n = std::min<size_t>(b.count - from, size_t(max - rows));
      if (obs) std::memcpy(obs + rows * od, b.obs.data() + from * od, n * od * sizeof(float));
      if (next_obs) std::memcpy(next_obs + rows * od, b.next_obs.data() + from * od, n * od * sizeof(float));
      if (actions) std::memcpy(actions + rows * ad, b.actions.data() + from * ad, n * ad * sizeof(float));
      if (rewards) std::memcpy(rewards + rows, b.rewards.data() + from, n * sizeof(float));
      if (terminals) std::memcpy(terminals + rows, b.terminals.data() + from, n);
      if (timeouts) std::memcpy(timeouts + rows, b.timeouts.data() + from, n);
      if (episode_ids) std::memcpy(episode_ids + rows, b.episode_ids.data() + from, n * sizeof(int64_t));
      if (step_ids) std::memcpy(step_ids + rows, b.step_ids.data() + from, n * sizeof(int32_t));
      const uint8_t origin = b.origin == msg::Origin::Synthetic ? 1 : 0;
      const int32_t writer = reader->writer_index.at(b.writer_name);
      for (size_t i = 0; i < n; ++i) {
        if (origins) origins[rows + int64_t(i)] = origin;
        if (writer_index) writer_index[rows + int64_t(i)] = writer;
      }
      rows += int64_t(n);
      reader->waiting_rows -= int64_t(n);
      reader->taken_of_front += n;
      if (reader->taken_of_front == b.count) {
        reader->waiting.pop_front();
        reader->taken_of_front = 0;
      }
    }
    return rows;
  });
}

const char* hipode_reader_writer_name(const hipode_reader* reader, int32_t index) {
  if (!reader || index < 0 || size_t(index) >= reader->writer_names.size()) return nullptr;
  return reader->writer_names[size_t(index)].c_str();
}

int hipode_reader_done(const hipode_reader* reader) { return reader && reader->reader->done() ? 1 : 0; }
int hipode_reader_complete(const hipode_reader* reader) { return reader && reader->reader->complete() ? 1 : 0; }

int hipode_reader_settle(hipode_reader* reader, int32_t timeout_ms) {
  return guarded("hipode_reader_settle", -1,
                 [&] { return reader->reader->settle(std::chrono::milliseconds(std::max(timeout_ms, 0))) ? 1 : 0; });
}

const char* hipode_reader_report(hipode_reader* reader) {
  return guarded("hipode_reader_report", static_cast<const char*>(nullptr), [&] {
    nlohmann::json j = reader->reader->report().to_json();
    if (const auto d = reader->reader->description())
      j["description"] = {{"task", d->task},
                          {"dataset", d->dataset},
                          {"source", d->source},
                          {"obs_dim", d->obs_dim},
                          {"action_dim", d->action_dim},
                          {"transition_count", d->transition_count},
                          {"episode_count", d->episode_count},
                          {"writer_count", d->writer_count},
                          {"obs_mean", d->obs_mean},
                          {"obs_std", d->obs_std},
                          {"reward_mean", d->reward_mean},
                          {"reward_std", d->reward_std}};
    reader->report = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    return reader->report.c_str();
  });
}

// ---- writers ---------------------------------------------------------------------------------

hipode_writer* hipode_writer_new(hipode_participant* participant, const char* stream, const char* writer_name,
                                 int synthetic, const char* generator_id, uint32_t obs_dim, uint32_t action_dim,
                                 uint64_t replay_capacity) {
  return guarded("hipode_writer_new", static_cast<hipode_writer*>(nullptr), [&] {
    if (!participant) throw std::invalid_argument("no participant");
    if (obs_dim == 0 || action_dim == 0) throw std::invalid_argument("obs_dim and action_dim must be positive");
    bus::StreamWriterOptions options;
    options.stream = text(stream);
    options.writer_name = text(writer_name).empty() ? "python" : text(writer_name);
    options.origin = synthetic ? msg::Origin::Synthetic : msg::Origin::Real;
    options.generator_id = text(generator_id);
    options.obs_dim = obs_dim;
    options.action_dim = action_dim;
    options.replay_capacity = size_t(replay_capacity);
    auto w = std::make_unique<hipode_writer>();
    w->writer = std::make_unique<bus::StreamWriter>(*participant->participant, options);
    w->obs_dim = obs_dim;
    w->action_dim = action_dim;
    return w.release();
  });
}

void hipode_writer_free(hipode_writer* writer) { delete writer; }

int hipode_writer_describe(hipode_writer* writer, const char* task, const char* dataset, const char* source,
                           uint64_t transition_count, uint64_t episode_count, uint32_t writer_count,
                           const float* obs_mean, const float* obs_std, float reward_mean, float reward_std) {
  return guarded("hipode_writer_describe", -1, [&] {
    msg::DatasetDescription d;
    d.stream = writer->writer->options().stream;
    d.task = text(task);
    d.dataset = text(dataset);
    d.source = text(source);
    d.obs_dim = writer->obs_dim;
    d.action_dim = writer->action_dim;
    d.transition_count = transition_count;
    d.episode_count = episode_count;
    d.writer_count = writer_count;
    if (obs_mean) d.obs_mean.assign(obs_mean, obs_mean + writer->obs_dim);
    if (obs_std) d.obs_std.assign(obs_std, obs_std + writer->obs_dim);
    d.reward_mean = reward_mean;
    d.reward_std = reward_std;
    writer->writer->describe(d);
    return 0;
  });
}

int hipode_writer_publish(hipode_writer* writer, uint32_t count, const float* obs, const float* actions,
                          const float* rewards, const float* next_obs, const uint8_t* terminals,
                          const uint8_t* timeouts, const int64_t* episode_ids, const int32_t* step_ids) {
  return guarded("hipode_writer_publish", -1, [&] {
    if (count == 0) return 0;
    if (!obs || !actions || !rewards || !next_obs)
      return fail("hipode_writer_publish: obs, actions, rewards and next_obs are required");
    const uint32_t od = writer->obs_dim, ad = writer->action_dim;
    msg::TransitionBatch b = writer->writer->recycled_batch();
    b.obs_dim = od;
    b.action_dim = ad;
    b.count = count;
    b.obs.assign(obs, obs + size_t(count) * od);
    b.next_obs.assign(next_obs, next_obs + size_t(count) * od);
    b.actions.assign(actions, actions + size_t(count) * ad);
    b.rewards.assign(rewards, rewards + count);
    if (terminals) b.terminals.assign(terminals, terminals + count);
    else b.terminals.assign(count, 0);
    if (timeouts) b.timeouts.assign(timeouts, timeouts + count);
    else b.timeouts.assign(count, 0);
    if (episode_ids) b.episode_ids.assign(episode_ids, episode_ids + count);
    else b.episode_ids.assign(count, 0);
    if (step_ids) b.step_ids.assign(step_ids, step_ids + count);
    else b.step_ids.assign(count, 0);
    writer->writer->publish(std::move(b));
    return 0;
  });
}

int hipode_writer_finish(hipode_writer* writer, int complete, const char* reason) {
  return guarded("hipode_writer_finish", -1, [&] {
    writer->writer->finish(complete ? msg::StreamStatus::Complete : msg::StreamStatus::Aborted, text(reason));
    return 0;
  });
}

int hipode_writer_wait_for_readers(hipode_writer* writer, uint32_t count, int32_t timeout_ms) {
  return guarded("hipode_writer_wait_for_readers", -1, [&] {
    return writer->writer->wait_for_matched_readers(count, std::chrono::milliseconds(std::max(timeout_ms, 0))) ? 1 : 0;
  });
}

int64_t hipode_writer_wait_for_complete_readers(hipode_writer* writer, uint32_t count, int32_t timeout_ms) {
  return guarded("hipode_writer_wait_for_complete_readers", int64_t(-1), [&] {
    return int64_t(writer->writer->wait_for_complete_readers(count, std::chrono::milliseconds(std::max(timeout_ms, 0))));
  });
}

uint64_t hipode_writer_batches_published(const hipode_writer* writer) { return writer ? writer->writer->batches_published() : 0; }
uint64_t hipode_writer_batches_resent(const hipode_writer* writer) { return writer ? writer->writer->batches_resent() : 0; }

// ---- status and reports ----------------------------------------------------------------------

hipode_status* hipode_status_new(hipode_participant* participant, const char* component_name, const char* role,
                                 const char* reads, const char* writes) {
  return guarded("hipode_status_new", static_cast<hipode_status*>(nullptr), [&] {
    if (!participant) throw std::invalid_argument("no participant");
    auto s = std::make_unique<hipode_status>();
    s->status = std::make_unique<bus::StatusPublisher>(*participant->participant, text(component_name), text(role));
    s->status->set_streams(split_names(reads), split_names(writes));
    return s.release();
  });
}

void hipode_status_free(hipode_status* status) { delete status; }

int hipode_status_update(hipode_status* status, int state, const char* detail, uint64_t items_in, uint64_t items_out) {
  return guarded("hipode_status_update", -1, [&] {
    if (state < 0 || state > 3) return fail("hipode_status_update: state " + std::to_string(state) + " is not 0..3");
    status->status->update(static_cast<msg::ComponentState>(state), text(detail), items_in, items_out);
    return 0;
  });
}

int hipode_status_set_metric(hipode_status* status, const char* name, double value) {
  return guarded("hipode_status_set_metric", -1, [&] {
    status->status->set_metric(text(name), value);
    return 0;
  });
}

int hipode_learner_report(hipode_participant* participant, const char* learner, const char* algorithm, uint64_t step,
                          uint64_t real_seen, uint64_t synthetic_seen, float return_mean, float return_std,
                          float normalized_score, float best_normalized_score) {
  return guarded("hipode_learner_report", -1, [&] {
    if (!participant) throw std::invalid_argument("no participant");
    if (!participant->reports)
      participant->reports = participant->participant->writer<msg::LearnerReport>(bus::kLearnerReportTopic, "status");
    msg::LearnerReport r;
    r.learner = text(learner);
    r.algorithm = text(algorithm);
    r.step = step;
    r.real_seen = real_seen;
    r.synthetic_seen = synthetic_seen;
    r.eval_return_mean = return_mean;
    r.eval_return_std = return_std;
    r.normalized_score = normalized_score;
    r.best_normalized_score = best_normalized_score;
    participant->matched_at_last_report = participant->reports.matched_readers();
    participant->reports.write(r);
    participant->last_report = std::move(r);
    return 0;
  });
}

hipode_episode* hipode_episode_new(const char* task) {
  return guarded("hipode_episode_new", static_cast<hipode_episode*>(nullptr), [&] {
    auto e = std::make_unique<hipode_episode>();
    e->task = tasks::Task::make(text(task));
    e->episode = std::make_unique<tasks::Episode>(e->task);
    return e.release();
  });
}

void hipode_episode_free(hipode_episode* episode) { delete episode; }

int hipode_episode_dims(const hipode_episode* episode, uint32_t* obs_dim, uint32_t* action_dim, uint32_t* max_steps) {
  if (!episode) return fail("hipode_episode_dims: no episode");
  if (obs_dim) *obs_dim = uint32_t(episode->task->observation_dim());
  if (action_dim) *action_dim = uint32_t(episode->task->action_dim());
  if (max_steps) *max_steps = uint32_t(episode->task->facts().max_episode_steps);
  return 0;
}

int hipode_episode_reset(hipode_episode* episode, uint64_t seed, float* obs) {
  return guarded("hipode_episode_reset", -1, [&] {
    episode->episode->reset(seed);
    const auto o = episode->episode->observation();
    for (size_t i = 0; i < o.size(); ++i) obs[i] = float(o[i]);
    episode->ready = true;
    return 0;
  });
}

int hipode_episode_step(hipode_episode* episode, const float* action, float* next_obs, double* reward, int* terminated,
                        int* truncated) {
  return guarded("hipode_episode_step", -1, [&] {
    if (!episode->ready) return fail("hipode_episode_step: the episode is done or was never reset (reset it)");
    const auto result = episode->episode->step(std::span<const float>(action, size_t(episode->task->action_dim())));
    const auto o = episode->episode->observation();
    for (size_t i = 0; i < o.size(); ++i) next_obs[i] = float(o[i]);
    *reward = result.reward;
    *terminated = result.terminated ? 1 : 0;
    *truncated = result.truncated ? 1 : 0;
    episode->ready = !result.done();
    return 0;
  });
}

double hipode_normalized_score(const char* task, double episode_return) {
  return guarded("hipode_normalized_score", std::nan(""),
                 [&] { return tasks::d4rl_normalized_score(tasks::parse_task_id(text(task)), episode_return); });
}

uint64_t hipode_evaluation_seed(uint64_t run_seed, int64_t episode) { return nn::evaluation_seed(run_seed, episode); }

int hipode_welch_t_test(const double* a, size_t na, const double* b, size_t nb, double confidence, double* out) {
  return guarded("hipode_welch_t_test", -1, [&] {
    if ((!a && na) || (!b && nb) || !out) throw std::invalid_argument("null array");
    const stats::WelchTest test = stats::welch_t_test({a, na}, {b, nb}, confidence);
    const double values[] = {test.mean_difference, test.t, test.dof, test.p_value, test.ci_low, test.ci_high};
    std::memcpy(out, values, sizeof values);
    return 0;
  });
}

int hipode_fill_pattern(uint64_t seed, uint64_t first, uint32_t count, uint32_t obs_dim, uint32_t action_dim, float* obs,
                        float* actions, float* rewards, float* next_obs, uint8_t* terminals, uint8_t* timeouts) {
  return guarded("hipode_fill_pattern", -1, [&] {
    msg::TransitionBatch b;
    bus::fill_pattern(b, seed, first, count, obs_dim, action_dim);
    if (obs) std::memcpy(obs, b.obs.data(), b.obs.size() * sizeof(float));
    if (actions) std::memcpy(actions, b.actions.data(), b.actions.size() * sizeof(float));
    if (rewards) std::memcpy(rewards, b.rewards.data(), b.rewards.size() * sizeof(float));
    if (next_obs) std::memcpy(next_obs, b.next_obs.data(), b.next_obs.size() * sizeof(float));
    if (terminals) std::memcpy(terminals, b.terminals.data(), b.terminals.size());
    if (timeouts) std::memcpy(timeouts, b.timeouts.data(), b.timeouts.size());
    return 0;
  });
}

}  // extern "C"
