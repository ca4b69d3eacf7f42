// hipode-learn: an offline RL learner (TD3+BC, IQL or CQL) fed by the bus or by files. On the bus it
// subscribes to the real stream and to any synthetic streams, keeps their transitions apart in a
// mixed replay (each batch a fixed synthetic share), starts once enough data arrived, keeps
// receiving while it trains, evaluates in the MuJoCo task and reports on the bus (hipode/status,
// hipode/learner_report). From files (--real-file, --synthetic-file) it does the same without the bus.
// A learner that starts with every stream complete (or on files) trains on the replay in canonical
// order: the same data and seed give the same run. The training itself is learn::TrainingRun
// (checkpointed; the same command resumes a stopped run bit-identically).
// Run folder: config.json, metrics.jsonl, evaluations.csv, learning_curve.png, checkpoint.ckpt,
// policy.ckpt, streams.json.
// Exit code: 0 trained with every stream complete and clean; 1 trained (or was interrupted) with a
// stream incomplete or rejected batches, the report says which; 2 error (options, no data before
// --timeout, dims of the real data unlike the task's).
#include <spdlog/spdlog.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>

#include <hipode/tasks/task.hpp>

#include "bus/cli.hpp"
#include "bus/dims_check.hpp"
#include "bus/status.hpp"
#include "bus/stream.hpp"
#include "learn/file_input.hpp"
#include "learn/learner_setup.hpp"
#include "learn/learning_curve.hpp"
#include "learn/mixed_replay.hpp"
#include "learn/training_run.hpp"
#include "runtime/announce.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

const std::atomic<bool>& g_stop = runtime::stop_requested();

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
std::chrono::milliseconds to_ms(double seconds) { return std::chrono::milliseconds(int64_t(seconds * 1000)); }

// A finite number for JSON (nlohmann writes NaN as null, which readers then trip over).
double finite_or(double v, double fallback) { return std::isfinite(v) ? v : fallback; }

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Train an offline RL learner (TD3+BC, IQL or CQL) on transitions from the bus (the real stream plus any\n"
      "synthetic streams) or from D4RL files (--real-file, --synthetic-file), mixed with a fixed synthetic share\n"
      "per batch. Evaluates in the MuJoCo task (D4RL normalized score), publishes LearnerReport and\n"
      "ComponentStatus (bus input only), writes a run folder. Checkpoints as it goes; the same command on the\n"
      "same data resumes a stopped run and ends bit-identical to an uninterrupted one.\n"
      "Exits 0 when trained with every stream complete, 1 when a stream was incomplete or had rejected\n"
      "batches (or on SIGINT/SIGTERM, after writing the run folder and a checkpoint), 2 on errors."};
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  std::string algo_name, name, real_stream = "real", task_name, run_dir, real_file;
  std::vector<std::string> synthetic_streams, synthetic_files;
  double synthetic_share = 0.1, synthetic_amount = 0, timeout_s = 300, writer_timeout_s = 10, drain_s = 10, description_grace_s = 3;
  uint64_t min_real = 0, min_synthetic = 0;
  bool json = false;
  learn::TrainingConfig tc;
  app.add_option("--algo", algo_name, "td3bc, iql or cql")
      ->required()
      ->check(CLI::IsMember({"td3bc", "iql", "cql"}));
  app.add_option("--name", name, "this learner's name on the bus and in reports (default: learn/<algo>)");
  app.add_option("--real-stream", real_stream, "the real data's stream")->capture_default_str();
  app.add_option("--synthetic-stream", synthetic_streams, "a synthetic stream; repeat for several (none: real data only)");
  app.add_option("--real-file", real_file, "train on this D4RL HDF5 file instead of the real stream (no bus)");
  app.add_option("--synthetic-file", synthetic_files, "with --real-file: a synthetic D4RL file; repeat for several");
  app.add_option("--synthetic-share", synthetic_share,
                 "synthetic samples per batch: round(share * batch size), 0 while no synthetic data arrived")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--synthetic-amount", synthetic_amount,
                 "keep round(amount x real transitions) synthetic ones, a subsample fixed by the data (needs every "
                 "stream complete at the start, or files; fewer is an error; 0: all)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--min-real", min_real,
                 "start training at this many real transitions (0: once the real stream is complete)")
      ->capture_default_str();
  app.add_option("--min-synthetic", min_synthetic,
                 "also wait for this many synthetic transitions, or until every synthetic stream is done (0: do not wait)")
      ->capture_default_str();
  app.add_option("--steps", tc.steps, "gradient steps")->check(CLI::Range(int64_t(1), int64_t(1) << 40))->capture_default_str();
  app.add_option("--batch-size", tc.batch_size, "transitions per gradient step")->check(CLI::Range(1, 1 << 16))->capture_default_str();
  app.add_option("--seed", tc.seed,
                 "seed of network init, noise and batch sampling; evaluation episode i resets with "
                 "nn::evaluation_seed(seed, i)")
      ->capture_default_str();
  app.add_option("--eval-every", tc.eval_every, "evaluate every N gradient steps (and after the last)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--eval-episodes", tc.eval_episodes, "deterministic episodes per evaluation")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--checkpoint-every", tc.checkpoint_every,
                 "write run-dir/checkpoint.ckpt every N gradient steps (0: at every evaluation), at the end and when stopped")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_flag("--fresh", tc.fresh, "ignore a checkpoint in the run folder and start over");
  app.add_option("--task", task_name, "evaluation task: hopper, halfcheetah or walker2d (default: the real data's description)");
  app.add_option("--log-every", tc.log_every, "write the training metrics to metrics.jsonl every N steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--poll-every", tc.poll_every, "receive from the bus (without waiting) every N steps while training")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  app.add_option("--run-dir", run_dir, "run folder (default: runs/<name>, i.e. runs/learn/<algo> for the default name)");
  app.add_option("--timeout", timeout_s,
                 "give up if no real transition arrived in this many seconds (exit 2); with some, start training anyway")
      ->capture_default_str();
  app.add_option("--writer-timeout", writer_timeout_s, "seconds of silence after which a writer counts as lost")
      ->capture_default_str();
  app.add_option("--drain", drain_s, "after training, keep receiving up to this many seconds until every stream is done")
      ->capture_default_str();
  app.add_option("--description-grace", description_grace_s,
                 "seconds to wait for the real stream's description once its batches are in (0: do not wait)")
      ->capture_default_str();
  app.add_option("--progress-every", tc.progress_seconds, "seconds between progress lines on stderr")->capture_default_str();
  app.add_option("--td3bc-alpha", tc.configs.td3bc.alpha, "TD3+BC: lambda = alpha / mean|Q|")->capture_default_str();
  app.add_option("--iql-tau", tc.configs.iql.expectile, "IQL: expectile of the value regression")->capture_default_str();
  app.add_option("--iql-beta", tc.configs.iql.beta, "IQL: inverse temperature of the advantage weights")->capture_default_str();
  app.add_option("--cql-alpha", tc.configs.cql.cql_alpha, "CQL: weight of the conservative penalty")->capture_default_str();
  app.add_flag("--json", json, "print a JSON report as the last line of stdout");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help is a ParseError with exit code 0; every bad option is exit code 2, as every other error.
    return app.exit(e) == 0 ? 0 : 2;
  }
  bus_options.apply_logging();

  const bool from_files = !real_file.empty();
  if (from_files && !synthetic_streams.empty()) {
    spdlog::error("--real-file reads files, not the bus: give synthetic data as --synthetic-file, not --synthetic-stream");
    return 2;
  }
  if (!from_files && !synthetic_files.empty()) {
    spdlog::error("--synthetic-file needs --real-file (a learner reads either files or the bus)");
    return 2;
  }
  tc.algorithm = learn::parse_algorithm(algo_name);
  if (name.empty()) name = std::string("learn/") + learn::to_string(tc.algorithm);
  if (run_dir.empty()) run_dir = "runs/" + name;
  tc.run_dir = run_dir;
  std::vector<std::string> streams{real_stream};
  {
    std::set<std::string> seen{real_stream};
    for (const auto& s : synthetic_streams) {
      if (!seen.insert(s).second) {
        spdlog::error("stream '{}' given twice (--real-stream / --synthetic-stream)", s);
        return 2;
      }
      streams.push_back(s);
    }
  }
  if (synthetic_streams.empty() && synthetic_files.empty()) synthetic_share = 0;

  // What the final report needs, filled as the run goes.
  std::string error;
  bool interrupted = false, trained = false, canonical = false;
  std::vector<bus::StreamReport> reports;
  std::string normalizer_source;
  std::optional<tasks::TaskId> task_id;
  bus::DimsCheck dims_check(streams);
  std::optional<learn::MixedReplay> replay;
  std::optional<msg::DatasetDescription> file_description;
  learn::TrainingOutcome outcome;
  auto real_seen = [&] { return replay ? uint64_t(replay->real().size()) : 0; };
  auto synthetic_seen = [&] { return replay ? uint64_t(replay->synthetic().size()) : 0; };

  std::unique_ptr<bus::Participant> participant;
  std::vector<std::unique_ptr<bus::StreamReader>> readers;
  std::optional<bus::StatusPublisher> status;
  bus::Writer<msg::LearnerReport> learner_reports;
  if (!from_files) {
    try {
      participant = bus::make_participant(bus_options.config(name));
      for (const auto& s : streams) {
        bus::StreamReaderOptions options;
        options.stream = s;
        options.reader_name = name;
        options.writer_timeout = to_ms(writer_timeout_s);
        readers.push_back(std::make_unique<bus::StreamReader>(*participant, options));
      }
      status.emplace(*participant, name, "consumer");
      learner_reports = participant->writer<msg::LearnerReport>(bus::kLearnerReportTopic, "status");
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      return 2;
    }
    spdlog::info("{}: {} on stream '{}'{}{} ({})", name, learn::to_string(tc.algorithm), real_stream,
                 synthetic_streams.empty() ? "" : " + synthetic ",
                 fmt::format("{}", fmt::join(synthetic_streams, ", ")), participant->config().describe());
  } else {
    spdlog::info("{}: {} on file {}{}{}", name, learn::to_string(tc.algorithm), real_file,
                 synthetic_files.empty() ? "" : " + synthetic ", fmt::format("{}", fmt::join(synthetic_files, ", ")));
  }
  runtime::announce(json, "ready");
  runtime::stop_on_signals();

  // ---- Receiving -----------------------------------------------------------------------------
  // Batches that came before the real data's dims were known wait here.
  std::vector<std::pair<size_t, msg::TransitionBatch>> pending;
  std::vector<msg::TransitionBatch> incoming;
  uint64_t received_transitions = 0;
  auto admit = [&](size_t s, const msg::TransitionBatch& b) {
    if (dims_check.admit(s, b, uint32_t(replay->obs_dim()), uint32_t(replay->act_dim())))
      replay->add(b, s == 0 ? learn::DataSide::Real : learn::DataSide::Synthetic);
  };
  // The replay exists once the real data's dims are known: its description, else its first batch.
  auto ensure_replay = [&] {
    if (replay) return;
    std::optional<std::pair<uint32_t, uint32_t>> dims;
    const auto description = readers[0]->description();
    if (description && description->obs_dim && description->action_dim)
      dims = {description->obs_dim, description->action_dim};
    for (const auto& [s, b] : pending)
      if (!dims && s == 0) dims = {b.obs_dim, b.action_dim};
    if (!dims) return;
    replay.emplace(int(dims->first), int(dims->second), synthetic_share);
    if (description) replay->reserve(description->transition_count, 0);
    for (const auto& [s, b] : pending) admit(s, b);
    pending.clear();
    pending.shrink_to_fit();
  };
  auto poll_all = [&](std::chrono::milliseconds timeout) {
    for (size_t s = 0; s < readers.size(); ++s) {
      incoming.clear();
      readers[s]->poll(incoming, timeout);
      for (auto& b : incoming) {
        received_transitions += b.count;
        if (replay)
          admit(s, b);
        else
          pending.emplace_back(s, std::move(b));
      }
      ensure_replay();
    }
  };
  auto synthetic_done = [&] {
    for (size_t s = 1; s < readers.size(); ++s)
      if (!readers[s]->done()) return false;
    return true;
  };
  auto all_done = [&] {
    for (const auto& r : readers)
      if (!r->done()) return false;
    return true;
  };
  auto pending_real = [&] {
    uint64_t n = 0;
    for (const auto& [s, b] : pending)
      if (s == 0) n += b.count;
    return n;
  };
  auto real_description = [&]() -> std::optional<msg::DatasetDescription> {
    return from_files ? file_description : readers[0]->description();
  };

  const fs::path dir(run_dir);
  auto config_json = [&] {
    nlohmann::json c{{"name", name},
                     {"algo", learn::to_string(tc.algorithm)},
                     {"input", from_files ? "files" : "bus"},
                     {"real_stream", real_stream},
                     {"synthetic_streams", synthetic_streams},
                     {"real_file", real_file},
                     {"synthetic_files", synthetic_files},
                     {"synthetic_share", synthetic_share},
                     {"canonical_order", canonical},
                     {"synthetic_amount", synthetic_amount},
                     {"min_real", min_real},
                     {"min_synthetic", min_synthetic},
                     {"steps", tc.steps},
                     {"batch_size", tc.batch_size},
                     {"seed", tc.seed},
                     {"eval_every", tc.eval_every},
                     {"eval_episodes", tc.eval_episodes},
                     {"eval_seeds", "episode i resets with nn::evaluation_seed(seed, i)"},
                     {"checkpoint_every", tc.checkpoint_every},
                     {"task", task_id ? tasks::task_facts(*task_id).name : task_name},
                     {"log_every", tc.log_every},
                     {"poll_every", tc.poll_every},
                     {"run_dir", run_dir},
                     {"timeout", timeout_s},
                     {"writer_timeout", writer_timeout_s},
                     {"drain", drain_s},
                     {"description_grace", description_grace_s},
                     {"normalizer", normalizer_source},
                     {"obs_dim", replay ? replay->obs_dim() : 0},
                     {"action_dim", replay ? replay->act_dim() : 0},
                     {"algorithm_config", learn::config_json(tc.algorithm, tc.configs)}};
    if (!from_files) {
      c["vendor"] = bus_options.vendor;
      c["domain"] = bus_options.domain_id;
    }
    if (task_id) {
      const auto ref = tasks::d4rl_reference_returns(*task_id);
      c["d4rl_reference_returns"] = {{"random", ref.random}, {"expert", ref.expert}};
    }
    return c;
  };

  std::optional<learn::TrainingRun> run;
  try {
    if (from_files) {
      // ---- Reading the files -------------------------------------------------------------------
      learn::FileReplay files = learn::load_replay_files(real_file, synthetic_files, synthetic_share, real_stream);
      replay.emplace(std::move(files.replay));
      file_description = std::move(files.description);
      canonical = true;
    } else {
      // ---- Waiting for enough data ---------------------------------------------------------------
      const auto start = Clock::now();
      auto next_progress = start + to_ms(tc.progress_seconds);
      std::optional<Clock::time_point> real_done_since;
      for (;;) {
        poll_all(readers.size() > 1 ? 10ms : 50ms);
        const uint64_t real_now = real_seen() + pending_real();
        bool real_ready;
        if (min_real == 0) {
          real_ready = readers[0]->done();
          if (real_ready && !readers[0]->description()) {
            // The description travels on its own topic and may come after the last batch.
            if (!real_done_since) real_done_since = Clock::now();
            real_ready = seconds_since(*real_done_since) >= description_grace_s;
          }
        } else {
          real_ready = real_now >= min_real;
        }
        const bool synthetic_ready = min_synthetic == 0 || synthetic_seen() >= min_synthetic || synthetic_done();
        if (real_ready && synthetic_ready && real_now > 0) break;
        if (readers[0]->done() && real_now == 0) {
          if (!real_done_since) real_done_since = Clock::now();
          if (seconds_since(*real_done_since) >= description_grace_s)
            throw std::runtime_error("stream '" + real_stream + "' ended without a single accepted transition: " +
                                     readers[0]->report().summary());
        }
        if (g_stop) {
          interrupted = true;
          spdlog::warn("interrupted while waiting for data");
          break;
        }
        if (seconds_since(start) > timeout_s) {
          if (real_now == 0)
            throw std::runtime_error(fmt::format("no transition arrived on stream '{}' within {} s (--timeout)",
                                                 real_stream, timeout_s));
          spdlog::warn("--timeout {} s passed: training on what arrived ({} real, {} synthetic)", timeout_s, real_now,
                       synthetic_seen());
          break;
        }
        if (Clock::now() > next_progress) {
          std::vector<std::string> waits;
          if (!real_ready)
            waits.push_back(min_real ? fmt::format("{} real transitions ({} so far)", min_real, real_now)
                                     : fmt::format("stream '{}' to complete ({} so far: {})", real_stream, real_now,
                                                   readers[0]->report().summary()));
          if (!synthetic_ready)
            waits.push_back(fmt::format("{} synthetic transitions ({} so far)", min_synthetic, synthetic_seen()));
          spdlog::info("waiting for {}", fmt::join(waits, " and "));
          next_progress += to_ms(tc.progress_seconds);
        }
        status->running(fmt::format("waiting for data: {} real, {} synthetic", real_now, synthetic_seen()),
                        received_transitions, 0);
      }
      ensure_replay();
      // Complete streams: the order of arrival is forgotten (see learn::MixedReplay::canonicalize).
      if (replay && all_done()) {
        replay->canonicalize();
        canonical = true;
      }
    }

    // ---- Set-up: task, dims, normalizer, learner ---------------------------------------------
    if (!interrupted) {
      if (!replay || replay->real().size() == 0)
        throw std::runtime_error("no real transition of the real data's dims arrived");
      if (synthetic_amount > 0 && synthetic_share > 0) {
        if (!canonical)
          throw std::runtime_error("--synthetic-amount needs every stream complete when training starts (wait with "
                                   "--min-synthetic), or files");
        const std::size_t keep = learn::synthetic_limit(synthetic_amount, replay->real().size());
        if (replay->synthetic().size() < keep)
          throw std::runtime_error(fmt::format(
              "--synthetic-amount {} asks for {} synthetic transitions ({} real), only {} arrived{}", synthetic_amount,
              keep, replay->real().size(), replay->synthetic().size(),
              from_files ? " in " + fmt::format("{}", fmt::join(synthetic_files, ", ")) : ""));
        replay->limit_synthetic(keep);
      }
      const auto description = real_description();
      if (task_name.empty()) {
        if (!description || description->task.empty())
          throw std::runtime_error("no --task given and the real data has no description naming one");
        task_name = description->task;
      }
      task_id = tasks::parse_task_id(task_name);
      const auto& facts = tasks::task_facts(*task_id);
      if (facts.observation_dim != replay->obs_dim() || facts.action_dim != replay->act_dim())
        throw std::runtime_error(fmt::format("{} has dims obs {} / action {}, task {} has {} / {}",
                                             from_files ? real_file : "stream '" + real_stream + "'", replay->obs_dim(),
                                             replay->act_dim(), facts.name, facts.observation_dim, facts.action_dim));
      tc.task = *task_id;
      nn::StateNormalizer normalizer = learn::real_stream_normalizer(description, replay->real(), normalizer_source);
      run.emplace(tc, *replay, std::move(normalizer));
      fs::create_directories(dir);
      write_file(dir / "config.json", config_json().dump(2) + "\n");
      spdlog::info("training {} for {} steps on {} real + {} synthetic transitions so far (share {}{}); normalizer: "
                   "{}; task {}; run folder {}",
                   learn::to_string(tc.algorithm), tc.steps, real_seen(), synthetic_seen(), synthetic_share,
                   canonical ? ", canonical order" : ", arrival order", normalizer_source, facts.name, run_dir);
    }
  } catch (const std::exception& e) {
    error = e.what();
  }

  // ---- Training ------------------------------------------------------------------------------
  if (error.empty() && !interrupted) {
    try {
      learn::TrainingRun::Hooks hooks;
      hooks.stop = &g_stop;
      auto next_status = Clock::now();  // outlives the hooks that capture it (they run in run() below)
      if (!from_files) {
        hooks.between_steps = [&](int64_t step) {
          poll_all(0ms);
          // The status is sent 4 times a second at most: build its text only then.
          if (Clock::now() < next_status) return;
          status->running(outcome.evaluations.empty()
                              ? fmt::format("step {}/{}", step, tc.steps)
                              : fmt::format("step {}/{}, score {:.1f} (best {:.1f})", step, tc.steps,
                                            outcome.evaluations.back().normalized,
                                            outcome.evaluations.back().best_normalized),
                          received_transitions, uint64_t(step));
          next_status = Clock::now() + 250ms;
        };
        hooks.on_evaluation = [&](const learn::Evaluation& e, const nn::Metrics& metrics) {
          outcome.evaluations.push_back(e);  // for the status text; run() returns the whole history
          msg::LearnerReport report;
          report.learner = name;
          report.algorithm = learn::to_string(tc.algorithm);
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
          learner_reports.write(report);
        };
      }
      trained = true;
      runtime::announce(json, "training");  // for launchers and tests: the data wait is over
      outcome = run->run(hooks);
      interrupted = outcome.interrupted;
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  const int64_t step = outcome.steps_done;
  const auto& evaluations = outcome.evaluations;

  // ---- Closing the streams -------------------------------------------------------------------
  try {
    if (!from_files && error.empty() && !interrupted) {
      const auto drain_start = Clock::now();
      if (!all_done()) spdlog::info("training done; receiving up to {} s more until every stream is done", drain_s);
      while (!all_done() && seconds_since(drain_start) < drain_s && !g_stop) poll_all(20ms);
      // Tell every writer it may stop (it lingers until then).
      if (!bus::settle_all(readers, &g_stop)) spdlog::warn("not every writer acknowledged this reader's completion");
    }
  } catch (const std::exception& e) {
    spdlog::warn("while closing the streams: {}", e.what());
  }

  bool clean = true;
  for (size_t s = 0; s < readers.size(); ++s) {
    reports.push_back(dims_check.adjust(s, readers[s]->report()));
    const auto& r = reports.back();
    spdlog::info("{}", r.summary());
    if (!r.complete || r.batches_rejected) {
      clean = false;
      spdlog::error("stream '{}' not complete and clean: {} of its batches rejected, {}", r.stream, r.batches_rejected,
                    r.complete ? "complete" : "incomplete");
    }
  }
  const bool complete = error.empty() && clean && !interrupted && step == tc.steps;

  // ---- The run folder and the report ---------------------------------------------------------
  nlohmann::json streams_json = nlohmann::json::array();
  for (const auto& r : reports) streams_json.push_back(r.to_json());
  try {
    if (trained || interrupted || fs::exists(dir)) {
      fs::create_directories(dir);
      write_file(dir / "config.json", config_json().dump(2) + "\n");
      write_file(dir / "streams.json", streams_json.dump(2) + "\n");
      if (!fs::exists(dir / "evaluations.csv"))
        write_file(dir / "evaluations.csv", "step,return_mean,return_std,normalized,best_normalized,real_seen,synthetic_seen\n");
      if (!fs::exists(dir / "metrics.jsonl")) write_file(dir / "metrics.jsonl", "");
      std::vector<learn::CurvePoint> points;
      for (const auto& e : evaluations) points.push_back({double(e.step), e.normalized});
      const auto description = real_description();
      const std::string real_source = from_files ? real_file : real_stream;
      const std::string real_data = description && !description->dataset.empty()
                                        ? fmt::format("{} '{}'", real_source, description->dataset)
                                        : real_source;
      const auto& synthetic_sources = from_files ? synthetic_files : synthetic_streams;
      const std::string data = synthetic_sources.empty()
                                   ? real_data + " only"
                                   : fmt::format("{} + {} (share {})", real_data, fmt::join(synthetic_sources, ", "),
                                                 synthetic_share);
      learn::draw_learning_curve((dir / "learning_curve.png").string(),
                                 fmt::format("{} on {}: {} ({})", learn::to_string(tc.algorithm),
                                             task_id ? tasks::task_facts(*task_id).name : task_name, data, name),
                                 points);
    }
  } catch (const std::exception& e) {
    if (error.empty()) error = std::string("writing the run folder: ") + e.what();
  }

  const double rate = outcome.train_seconds > 0 ? double(step - outcome.resumed_from) / outcome.train_seconds : 0.0;
  if (!error.empty()) {
    spdlog::error("{}", error);
    if (status) status->failed(error);
  } else if (interrupted) {
    if (status) status->failed(fmt::format("interrupted at step {}/{}", step, tc.steps));
  } else if (status) {
    // Trained: Done, and the detail says if the data was not all there (the exit code is then 1).
    std::vector<std::string> unclean;
    for (const auto& r : reports)
      if (!r.complete || r.batches_rejected)
        unclean.push_back(fmt::format("'{}' {}{}", r.stream, r.complete ? "complete" : "incomplete",
                                      r.batches_rejected ? fmt::format(", {} batches rejected", r.batches_rejected) : ""));
    status->done(fmt::format("done: {} steps, score {:.1f} (best {:.1f}){}", step,
                             evaluations.empty() ? 0.0 : evaluations.back().normalized,
                             evaluations.empty() ? 0.0 : evaluations.back().best_normalized,
                             unclean.empty() ? "" : fmt::format("; stream {}", fmt::join(unclean, ", stream "))),
                 received_transitions, uint64_t(step));
  }
  // The last report is often written just before exit: let matched readers have it (as the status).
  if (learner_reports) learner_reports.wait_for_acknowledgments(2s);
  spdlog::info("{}: {} steps{}; {} real + {} synthetic transitions; {}", name, step,
               outcome.resumed_from ? fmt::format(" (resumed at {})", outcome.resumed_from) : "", real_seen(),
               synthetic_seen(), complete ? "complete" : "NOT complete");

  if (json) {
    nlohmann::json j{{"name", name},
                     {"algo", learn::to_string(tc.algorithm)},
                     {"input", from_files ? "files" : "bus"},
                     {"task", task_id ? tasks::task_facts(*task_id).name : task_name},
                     {"real_received", real_seen()},
                     {"synthetic_received", synthetic_seen()},
                     {"canonical_order", canonical},
                     {"steps", step},
                     {"resumed_from", outcome.resumed_from},
                     {"steps_per_s", rate},
                     {"train_seconds", outcome.train_seconds},
                     {"eval_seconds", outcome.eval_seconds},
                     {"last_score", evaluations.empty() ? 0.0 : finite_or(evaluations.back().normalized, 0.0)},
                     {"best_score", evaluations.empty() ? 0.0 : finite_or(evaluations.back().best_normalized, 0.0)},
                     {"last_return_mean", evaluations.empty() ? 0.0 : finite_or(evaluations.back().return_mean, 0.0)},
                     {"last_return_std", evaluations.empty() ? 0.0 : finite_or(evaluations.back().return_std, 0.0)},
                     {"run_dir", run_dir},
                     {"streams", streams_json},
                     {"interrupted", interrupted},
                     {"error", error},
                     {"complete", complete}};
    if (!from_files) j["vendor"] = bus_options.vendor;
    j["evaluations"] = nlohmann::json::array();
    for (const auto& e : evaluations)
      j["evaluations"].push_back({{"step", e.step}, {"score", finite_or(e.normalized, 0.0)}, {"return_mean", finite_or(e.return_mean, 0.0)}});
    std::cout << j.dump() << std::endl;
  }
  if (!error.empty()) return 2;
  return complete ? 0 : 1;
}
