#include "learn/learner_stage.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>

#include "learn/file_input.hpp"
#include "learn/learner_setup.hpp"
#include "learn/learning_curve.hpp"

namespace hipode::learn {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
std::chrono::milliseconds to_ms(double seconds) { return std::chrono::milliseconds(int64_t(seconds * 1000)); }

// A finite number for JSON (nlohmann writes NaN as null, which readers then trip over).
double finite_or(double v, double fallback) { return std::isfinite(v) ? v : fallback; }

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::vector<std::string> stream_names(const LearnerStageConfig& c) {
  std::vector<std::string> streams{c.real_stream};
  streams.insert(streams.end(), c.synthetic_streams.begin(), c.synthetic_streams.end());
  return streams;
}

}  // namespace

std::string LearnerStageConfig::resolve() {
  if (from_files() && !synthetic_streams.empty())
    return "--real-file reads files, not the bus: give synthetic data as --synthetic-file, not --synthetic-stream";
  if (!from_files() && !synthetic_files.empty())
    return "--synthetic-file needs --real-file (a learner reads either files or the bus)";
  if (name.empty()) name = std::string("learn/") + to_string(training.algorithm);
  if (training.run_dir.empty()) training.run_dir = "runs/" + name;
  std::set<std::string> seen{real_stream};
  for (const auto& s : synthetic_streams)
    if (!seen.insert(s).second) return "stream '" + s + "' given twice (--real-stream / --synthetic-stream)";
  if (synthetic_streams.empty() && synthetic_files.empty()) synthetic_share = 0;
  return "";
}

LearnerStage::LearnerStage(LearnerStageConfig config, bus::Participant* participant)
    : config_(std::move(config)), participant_(participant), streams_(stream_names(config_)), dims_check_(streams_) {
  const char* algorithm = to_string(config_.training.algorithm);
  if (config_.from_files()) {
    spdlog::info("{}: {} on file {}{}{}", config_.name, algorithm, config_.real_file,
                 config_.synthetic_files.empty() ? "" : " + synthetic ",
                 fmt::format("{}", fmt::join(config_.synthetic_files, ", ")));
    return;
  }
  if (!participant_) throw std::invalid_argument("LearnerStage: a learner on the bus needs a participant");
  for (const auto& s : streams_) {
    bus::StreamReaderOptions options;
    options.stream = s;
    options.reader_name = config_.name;
    options.writer_timeout = to_ms(config_.writer_timeout_s);
    readers_.push_back(std::make_unique<bus::StreamReader>(*participant_, options));
  }
  status_.emplace(*participant_, config_.name, "consumer");
  status_->set_streams(streams_, {});
  learner_reports_ = participant_->writer<msg::LearnerReport>(bus::kLearnerReportTopic, "status");
  spdlog::info("{}: {} on stream '{}'{}{} ({})", config_.name, algorithm, config_.real_stream,
               config_.synthetic_streams.empty() ? "" : " + synthetic ",
               fmt::format("{}", fmt::join(config_.synthetic_streams, ", ")), participant_->config().describe());
}

LearnerStage::~LearnerStage() = default;

// ---- Receiving -------------------------------------------------------------------------------

void LearnerStage::admit(std::size_t s, const msg::TransitionBatch& b) {
  if (dims_check_.admit(s, b, uint32_t(replay_->obs_dim()), uint32_t(replay_->act_dim())))
    replay_->add(b, s == 0 ? DataSide::Real : DataSide::Synthetic);
}

// The replay exists once the real data's dims are known: its description, else its first batch.
void LearnerStage::ensure_replay() {
  if (replay_) return;
  std::optional<std::pair<uint32_t, uint32_t>> dims;
  const auto description = readers_[0]->description();
  if (description && description->obs_dim && description->action_dim) dims = {description->obs_dim, description->action_dim};
  for (const auto& [s, b] : pending_)
    if (!dims && s == 0) dims = {b.obs_dim, b.action_dim};
  if (!dims) return;
  replay_.emplace(int(dims->first), int(dims->second), config_.synthetic_share);
  if (description) replay_->reserve(description->transition_count, 0);
  for (const auto& [s, b] : pending_) admit(s, b);
  pending_.clear();
  pending_.shrink_to_fit();
}

void LearnerStage::poll_all(std::chrono::milliseconds timeout) {
  for (std::size_t s = 0; s < readers_.size(); ++s) {
    incoming_.clear();
    readers_[s]->poll(incoming_, timeout);
    if (!incoming_.empty() && !first_batch_at_) first_batch_at_ = Clock::now();
    for (auto& b : incoming_) {
      received_transitions_ += b.count;
      if (replay_)
        admit(s, b);
      else
        pending_.emplace_back(s, std::move(b));
    }
    ensure_replay();
  }
  if (first_batch_at_ && !streams_done_at_ && all_done()) streams_done_at_ = Clock::now();
}

bool LearnerStage::synthetic_done() const {
  for (std::size_t s = 1; s < readers_.size(); ++s)
    if (!readers_[s]->done()) return false;
  return true;
}

bool LearnerStage::all_done() const {
  for (const auto& r : readers_)
    if (!r->done()) return false;
  return true;
}

std::uint64_t LearnerStage::pending_real() const {
  uint64_t n = 0;
  for (const auto& [s, b] : pending_)
    if (s == 0) n += b.count;
  return n;
}

std::uint64_t LearnerStage::real_seen() const { return replay_ ? uint64_t(replay_->real().size()) : 0; }
std::uint64_t LearnerStage::synthetic_seen() const { return replay_ ? uint64_t(replay_->synthetic().size()) : 0; }

std::optional<msg::DatasetDescription> LearnerStage::real_description() const {
  return config_.from_files() ? file_description_ : readers_[0]->description();
}

nlohmann::json LearnerStage::config_json() const {
  const LearnerStageConfig& c = config_;
  const TrainingConfig& tc = c.training;
  nlohmann::json j{{"name", c.name},
                   {"algo", to_string(tc.algorithm)},
                   {"input", c.from_files() ? "files" : "bus"},
                   {"real_stream", c.real_stream},
                   {"synthetic_streams", c.synthetic_streams},
                   {"real_file", c.real_file},
                   {"synthetic_files", c.synthetic_files},
                   {"synthetic_share", c.synthetic_share},
                   {"canonical_order", canonical_},
                   {"synthetic_amount", c.synthetic_amount},
                   {"min_real", c.min_real},
                   {"min_synthetic", c.min_synthetic},
                   {"steps", tc.steps},
                   {"batch_size", tc.batch_size},
                   {"seed", tc.seed},
                   {"eval_every", tc.eval_every},
                   {"eval_episodes", tc.eval_episodes},
                   {"eval_seeds", "episode i resets with nn::evaluation_seed(seed, i)"},
                   {"checkpoint_every", tc.checkpoint_every},
                   {"task", task_id_ ? tasks::task_facts(*task_id_).name : c.task_name},
                   {"log_every", tc.log_every},
                   {"poll_every", tc.poll_every},
                   {"run_dir", tc.run_dir.string()},
                   {"timeout", c.timeout_s},
                   {"writer_timeout", c.writer_timeout_s},
                   {"drain", c.drain_s},
                   {"description_grace", c.description_grace_s},
                   {"normalizer", normalizer_source_},
                   {"obs_dim", replay_ ? replay_->obs_dim() : 0},
                   {"action_dim", replay_ ? replay_->act_dim() : 0},
                   {"algorithm_config", learn::config_json(tc.algorithm, tc.configs)}};
  if (!c.from_files()) {
    j["vendor"] = c.vendor;
    j["domain"] = c.domain_id;
  }
  if (task_id_) {
    const auto ref = tasks::d4rl_reference_returns(*task_id_);
    j["d4rl_reference_returns"] = {{"random", ref.random}, {"expert", ref.expert}};
  }
  return j;
}

// ---- The run ---------------------------------------------------------------------------------

LearnerStageResult LearnerStage::run(const std::atomic<bool>& stop, const std::function<void()>& on_training) {
  try {
    if (config_.from_files()) {
      FileReplay files = load_replay_files(config_.real_file, config_.synthetic_files, config_.synthetic_share,
                                           config_.real_stream);
      replay_.emplace(std::move(files.replay));
      file_description_ = std::move(files.description);
      canonical_ = true;
    } else {
      wait_for_data(stop);
    }
    if (!interrupted_) set_up();
  } catch (const std::exception& e) {
    error_ = e.what();
  }
  if (error_.empty() && !interrupted_) train(stop, on_training);
  close_streams(stop);
  write_run_folder();
  return finish();
}

void LearnerStage::wait_for_data(const std::atomic<bool>& stop) {
  const LearnerStageConfig& c = config_;
  const auto start = Clock::now();
  auto next_progress = start + to_ms(c.training.progress_seconds);
  std::optional<Clock::time_point> real_done_since;
  for (;;) {
    poll_all(readers_.size() > 1 ? 10ms : 50ms);
    const uint64_t real_now = real_seen() + pending_real();
    bool real_ready;
    if (c.min_real == 0) {
      real_ready = readers_[0]->done();
      if (real_ready && !readers_[0]->description()) {
        // The description travels on its own topic and may come after the last batch.
        if (!real_done_since) real_done_since = Clock::now();
        real_ready = seconds_since(*real_done_since) >= c.description_grace_s;
      }
    } else {
      real_ready = real_now >= c.min_real;
    }
    const bool synthetic_ready = c.min_synthetic == 0 || synthetic_seen() >= c.min_synthetic || synthetic_done();
    if (real_ready && synthetic_ready && real_now > 0) break;
    if (readers_[0]->done() && real_now == 0) {
      if (!real_done_since) real_done_since = Clock::now();
      if (seconds_since(*real_done_since) >= c.description_grace_s)
        throw std::runtime_error("stream '" + c.real_stream + "' ended without a single accepted transition: " +
                                 readers_[0]->report().summary());
    }
    if (stop) {
      interrupted_ = true;
      spdlog::warn("interrupted while waiting for data");
      break;
    }
    if (seconds_since(start) > c.timeout_s) {
      if (real_now == 0)
        throw std::runtime_error(
            fmt::format("no transition arrived on stream '{}' within {} s (--timeout)", c.real_stream, c.timeout_s));
      spdlog::warn("--timeout {} s passed: training on what arrived ({} real, {} synthetic)", c.timeout_s, real_now,
                   synthetic_seen());
      break;
    }
    if (Clock::now() > next_progress) {
      std::vector<std::string> waits;
      if (!real_ready)
        waits.push_back(c.min_real ? fmt::format("{} real transitions ({} so far)", c.min_real, real_now)
                                   : fmt::format("stream '{}' to complete ({} so far: {})", c.real_stream, real_now,
                                                 readers_[0]->report().summary()));
      if (!synthetic_ready)
        waits.push_back(fmt::format("{} synthetic transitions ({} so far)", c.min_synthetic, synthetic_seen()));
      spdlog::info("waiting for {}", fmt::join(waits, " and "));
      next_progress += to_ms(c.training.progress_seconds);
    }
    status_->running(fmt::format("waiting for data: {} real, {} synthetic", real_now, synthetic_seen()),
                     received_transitions_, 0);
  }
  ensure_replay();
  // Complete streams: the order of arrival is forgotten (see MixedReplay::canonicalize).
  if (replay_ && all_done()) {
    replay_->canonicalize();
    canonical_ = true;
  }
}

void LearnerStage::set_up() {
  LearnerStageConfig& c = config_;
  if (!replay_ || replay_->real().size() == 0) throw std::runtime_error("no real transition of the real data's dims arrived");
  if (c.synthetic_amount > 0 && c.synthetic_share > 0) {
    if (!canonical_)
      throw std::runtime_error("--synthetic-amount needs every stream complete when training starts (wait with "
                               "--min-synthetic), or files");
    const std::size_t keep = synthetic_limit(c.synthetic_amount, replay_->real().size());
    if (replay_->synthetic().size() < keep)
      throw std::runtime_error(fmt::format(
          "--synthetic-amount {} asks for {} synthetic transitions ({} real), only {} arrived{}", c.synthetic_amount,
          keep, replay_->real().size(), replay_->synthetic().size(),
          c.from_files() ? " in " + fmt::format("{}", fmt::join(c.synthetic_files, ", ")) : ""));
    replay_->limit_synthetic(keep);
  }
  const auto description = real_description();
  if (c.task_name.empty()) {
    if (!description || description->task.empty())
      throw std::runtime_error("no --task given and the real data has no description naming one");
    c.task_name = description->task;
  }
  task_id_ = tasks::parse_task_id(c.task_name);
  const auto& facts = tasks::task_facts(*task_id_);
  if (facts.observation_dim != replay_->obs_dim() || facts.action_dim != replay_->act_dim())
    throw std::runtime_error(fmt::format("{} has dims obs {} / action {}, task {} has {} / {}",
                                         c.from_files() ? c.real_file : "stream '" + c.real_stream + "'",
                                         replay_->obs_dim(), replay_->act_dim(), facts.name, facts.observation_dim,
                                         facts.action_dim));
  c.training.task = *task_id_;
  nn::StateNormalizer normalizer = real_stream_normalizer(description, replay_->real(), normalizer_source_);
  run_.emplace(c.training, *replay_, std::move(normalizer));
  fs::create_directories(c.training.run_dir);
  write_file(c.training.run_dir / "config.json", config_json().dump(2) + "\n");
  spdlog::info("training {} for {} steps on {} real + {} synthetic transitions so far (share {}{}); normalizer: "
               "{}; task {}; run folder {}",
               to_string(c.training.algorithm), c.training.steps, real_seen(), synthetic_seen(), c.synthetic_share,
               canonical_ ? ", canonical order" : ", arrival order", normalizer_source_, facts.name,
               c.training.run_dir.string());
}

void LearnerStage::train(const std::atomic<bool>& stop, const std::function<void()>& on_training) {
  const TrainingConfig& tc = config_.training;
  try {
    TrainingRun::Hooks hooks;
    hooks.stop = &stop;
    auto next_status = Clock::now();  // outlives the hooks that capture it (they run in run() below)
    if (!config_.from_files()) {
      hooks.between_steps = [&](int64_t step) {
        poll_all(0ms);
        // The status is sent 4 times a second at most: build its text only then.
        if (Clock::now() < next_status) return;
        status_->set_metric("step", double(step));
        status_->set_metric("steps", double(tc.steps));
        status_->running(outcome_.evaluations.empty()
                             ? fmt::format("step {}/{}", step, tc.steps)
                             : fmt::format("step {}/{}, score {:.1f} (best {:.1f})", step, tc.steps,
                                           outcome_.evaluations.back().normalized,
                                           outcome_.evaluations.back().best_normalized),
                         received_transitions_, uint64_t(step));
        next_status = Clock::now() + 250ms;
      };
      hooks.on_evaluation = [&](const Evaluation& e, const nn::Metrics& metrics) {
        outcome_.evaluations.push_back(e);  // for the status text; run() returns the whole history
        msg::LearnerReport report;
        report.learner = config_.name;
        report.algorithm = to_string(tc.algorithm);
        report.step = uint64_t(e.step);
        report.real_seen = e.real_seen;
        report.synthetic_seen = e.synthetic_seen;
        report.eval_return_mean = float(e.return_mean);
        report.eval_return_std = float(e.return_std);
        report.normalized_score = float(e.normalized);
        report.best_normalized_score = float(e.best_normalized);
        for (const auto& [k, v] : metrics) {
          report.metric_names.push_back(k);
          report.metric_values.push_back(float(v));
        }
        matched_at_last_report_ = learner_reports_.matched_readers();
        learner_reports_.write(report);
        last_report_ = std::move(report);
      };
    }
    trained_ = true;
    if (on_training) on_training();  // for launchers and tests: the data wait is over
    outcome_ = run_->run(hooks);
    interrupted_ = outcome_.interrupted;
  } catch (const std::exception& e) {
    error_ = e.what();
  }
}

void LearnerStage::close_streams(const std::atomic<bool>& stop) {
  try {
    if (!config_.from_files() && error_.empty() && !interrupted_) {
      const auto drain_start = Clock::now();
      if (!all_done()) spdlog::info("training done; receiving up to {} s more until every stream is done", config_.drain_s);
      while (!all_done() && seconds_since(drain_start) < config_.drain_s && !stop) poll_all(20ms);
      // Tell every writer it may stop (it lingers until then).
      if (!bus::settle_all(readers_, &stop)) spdlog::warn("not every writer acknowledged this reader's completion");
    }
  } catch (const std::exception& e) {
    spdlog::warn("while closing the streams: {}", e.what());
  }
  for (std::size_t s = 0; s < readers_.size(); ++s) {
    reports_.push_back(dims_check_.adjust(s, readers_[s]->report()));
    const auto& r = reports_.back();
    spdlog::info("{}", r.summary());
    if (!r.complete || r.batches_rejected)
      spdlog::error("stream '{}' not complete and clean: {} of its batches rejected, {}", r.stream, r.batches_rejected,
                    r.complete ? "complete" : "incomplete");
  }
}

void LearnerStage::write_run_folder() {
  const LearnerStageConfig& c = config_;
  const fs::path& dir = c.training.run_dir;
  nlohmann::json streams_json = nlohmann::json::array();
  for (const auto& r : reports_) streams_json.push_back(r.to_json());
  try {
    if (trained_ || interrupted_ || fs::exists(dir)) {
      fs::create_directories(dir);
      write_file(dir / "config.json", config_json().dump(2) + "\n");
      write_file(dir / "streams.json", streams_json.dump(2) + "\n");
      if (!fs::exists(dir / "evaluations.csv"))
        write_file(dir / "evaluations.csv", "step,return_mean,return_std,normalized,best_normalized,real_seen,synthetic_seen\n");
      if (!fs::exists(dir / "metrics.jsonl")) write_file(dir / "metrics.jsonl", "");
      std::vector<CurvePoint> points;
      for (const auto& e : outcome_.evaluations) points.push_back({double(e.step), e.normalized});
      const auto description = real_description();
      const std::string real_source = c.from_files() ? c.real_file : c.real_stream;
      const std::string real_data = description && !description->dataset.empty()
                                        ? fmt::format("{} '{}'", real_source, description->dataset)
                                        : real_source;
      const auto& synthetic_sources = c.from_files() ? c.synthetic_files : c.synthetic_streams;
      const std::string data = synthetic_sources.empty()
                                   ? real_data + " only"
                                   : fmt::format("{} + {} (share {})", real_data, fmt::join(synthetic_sources, ", "),
                                                 c.synthetic_share);
      draw_learning_curve((dir / "learning_curve.png").string(),
                          fmt::format("{} on {}: {} ({})", to_string(c.training.algorithm),
                                      task_id_ ? tasks::task_facts(*task_id_).name : c.task_name, data, c.name),
                          points);
    }
  } catch (const std::exception& e) {
    if (error_.empty()) error_ = std::string("writing the run folder: ") + e.what();
  }
}

LearnerStageResult LearnerStage::finish() {
  const LearnerStageConfig& c = config_;
  const TrainingConfig& tc = c.training;
  const int64_t step = outcome_.steps_done;
  const auto& evaluations = outcome_.evaluations;
  bool clean = true;
  for (const auto& r : reports_)
    if (!r.complete || r.batches_rejected) clean = false;
  const bool complete = error_.empty() && clean && !interrupted_ && step == tc.steps;

  const double rate = outcome_.train_seconds > 0 ? double(step - outcome_.resumed_from) / outcome_.train_seconds : 0.0;
  if (!error_.empty()) {
    spdlog::error("{}", error_);
    if (status_) status_->failed(error_);
  } else if (interrupted_) {
    if (status_) status_->failed(fmt::format("interrupted at step {}/{}", step, tc.steps));
  } else if (status_) {
    // Trained: Done, and the detail says if the data was not all there (the exit code is then 1).
    std::vector<std::string> unclean;
    for (const auto& r : reports_)
      if (!r.complete || r.batches_rejected)
        unclean.push_back(fmt::format("'{}' {}{}", r.stream, r.complete ? "complete" : "incomplete",
                                      r.batches_rejected ? fmt::format(", {} batches rejected", r.batches_rejected) : ""));
    status_->done(fmt::format("done: {} steps, score {:.1f} (best {:.1f}){}", step,
                              evaluations.empty() ? 0.0 : evaluations.back().normalized,
                              evaluations.empty() ? 0.0 : evaluations.back().best_normalized,
                              unclean.empty() ? "" : fmt::format("; stream {}", fmt::join(unclean, ", stream "))),
                  received_transitions_, uint64_t(step));
  }
  // The last report is often written just before exit: as the status does, let the pipeline's
  // report readers (HIPODE_REPORT_READERS: the dashboard hipode-launch started) match and have it.
  // A reader of the other vendor can see this writer well before this writer sees it.
  if (learner_reports_ && last_report_) {
    const uint32_t expected = bus::readers_from_environment("HIPODE_REPORT_READERS");
    if (learner_reports_.matched_readers() < expected)
      spdlog::info("{}: waiting up to 10 s for {} of {} report readers to match (HIPODE_REPORT_READERS)", c.name,
                   expected - learner_reports_.matched_readers(), expected);
    bus::deliver_last_word(learner_reports_, *last_report_, matched_at_last_report_, expected, 10s, 2s);
  }
  spdlog::info("{}: {} steps{}; {} real + {} synthetic transitions; {}", c.name, step,
               outcome_.resumed_from ? fmt::format(" (resumed at {})", outcome_.resumed_from) : "", real_seen(),
               synthetic_seen(), complete ? "complete" : "NOT complete");

  nlohmann::json streams_json = nlohmann::json::array();
  for (const auto& r : reports_) streams_json.push_back(r.to_json());
  LearnerStageResult result;
  result.report = {{"name", c.name},
                   {"algo", to_string(tc.algorithm)},
                   {"input", c.from_files() ? "files" : "bus"},
                   {"task", task_id_ ? tasks::task_facts(*task_id_).name : c.task_name},
                   {"real_received", real_seen()},
                   {"synthetic_received", synthetic_seen()},
                   {"canonical_order", canonical_},
                   {"steps", step},
                   {"resumed_from", outcome_.resumed_from},
                   {"steps_per_s", rate},
                   {"train_seconds", outcome_.train_seconds},
                   {"eval_seconds", outcome_.eval_seconds},
                   // From the first batch to every stream done (null: they never were).
                   {"receive_seconds", first_batch_at_ && streams_done_at_
                                           ? nlohmann::json(std::chrono::duration<double>(*streams_done_at_ - *first_batch_at_).count())
                                           : nlohmann::json()},
                   {"last_score", evaluations.empty() ? 0.0 : finite_or(evaluations.back().normalized, 0.0)},
                   {"best_score", evaluations.empty() ? 0.0 : finite_or(evaluations.back().best_normalized, 0.0)},
                   {"last_return_mean", evaluations.empty() ? 0.0 : finite_or(evaluations.back().return_mean, 0.0)},
                   {"last_return_std", evaluations.empty() ? 0.0 : finite_or(evaluations.back().return_std, 0.0)},
                   {"run_dir", tc.run_dir.string()},
                   {"streams", streams_json},
                   {"interrupted", interrupted_},
                   {"error", error_},
                   {"complete", complete}};
  if (!c.from_files()) result.report["vendor"] = c.vendor;
  result.report["evaluations"] = nlohmann::json::array();
  for (const auto& e : evaluations)
    result.report["evaluations"].push_back(
        {{"step", e.step}, {"score", finite_or(e.normalized, 0.0)}, {"return_mean", finite_or(e.return_mean, 0.0)}});
  result.exit_code = !error_.empty() ? 2 : complete ? 0 : 1;
  return result;
}

}  // namespace hipode::learn
