// hipode-learn: an offline RL learner (TD3+BC, IQL or CQL) fed by the bus. It subscribes to the
// real stream and to any synthetic streams, keeps their transitions apart in a mixed replay (each
// batch a fixed synthetic share), starts once enough data arrived, keeps receiving while it trains,
// evaluates in the MuJoCo task and reports on the bus (hipode/status, hipode/learner_report).
// Run folder: config.json, metrics.jsonl, evaluations.csv, learning_curve.png, policy.ckpt, streams.json.
// Exit code: 0 trained with every stream complete and clean; 1 trained (or was interrupted) with a
// stream incomplete or rejected batches, the report says which; 2 error (options, no data before
// --timeout, dims of the real data unlike the task's).
#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>

#include <hipode/tasks/task.hpp>

#include "bus/cli.hpp"
#include "bus/status.hpp"
#include "bus/stream.hpp"
#include "learn/dims_check.hpp"
#include "learn/learner_setup.hpp"
#include "learn/learning_curve.hpp"
#include "learn/mixed_replay.hpp"
#include "nn/learners/sac.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

const std::atomic<bool>& g_stop = runtime::stop_requested();

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
std::chrono::milliseconds to_ms(double seconds) { return std::chrono::milliseconds(int64_t(seconds * 1000)); }

std::string now_utc() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

// A finite number for JSON (nlohmann writes NaN as null, which readers then trip over).
double finite_or(double v, double fallback) { return std::isfinite(v) ? v : fallback; }

struct Evaluation {
  int64_t step;
  double return_mean, return_std, normalized, best_normalized;
  uint64_t real_seen, synthetic_seen;
};

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Train an offline RL learner (TD3+BC, IQL or CQL) on transitions from the bus: the real stream plus any\n"
      "synthetic streams, mixed with a fixed synthetic share per batch. Evaluates in the MuJoCo task (D4RL\n"
      "normalized score), publishes LearnerReport and ComponentStatus, writes a run folder.\n"
      "Exits 0 when trained with every stream complete, 1 when a stream was incomplete or had rejected\n"
      "batches (or on SIGINT/SIGTERM, after writing the run folder), 2 on errors."};
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  std::string algo_name, name, real_stream = "real", task_name, run_dir;
  std::vector<std::string> synthetic_streams;
  double synthetic_share = 0.1, timeout_s = 300, writer_timeout_s = 10, drain_s = 10, description_grace_s = 3,
         progress_s = 5;
  uint64_t min_real = 0, min_synthetic = 0, seed = 0;
  int64_t steps = 1'000'000, eval_every = 5000, log_every = 1000;
  int batch_size = 256, eval_episodes = 10, poll_every = 20;
  bool json = false;
  learn::AlgorithmConfigs configs;
  app.add_option("--algo", algo_name, "td3bc, iql or cql")
      ->required()
      ->check(CLI::IsMember({"td3bc", "iql", "cql"}));
  app.add_option("--name", name, "this learner's name on the bus and in reports (default: learn/<algo>)");
  app.add_option("--real-stream", real_stream, "the real data's stream")->capture_default_str();
  app.add_option("--synthetic-stream", synthetic_streams, "a synthetic stream; repeat for several (none: real data only)");
  app.add_option("--synthetic-share", synthetic_share,
                 "synthetic samples per batch: round(share * batch size), 0 while no synthetic data arrived")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--min-real", min_real,
                 "start training at this many real transitions (0: once the real stream is complete)")
      ->capture_default_str();
  app.add_option("--min-synthetic", min_synthetic,
                 "also wait for this many synthetic transitions, or until every synthetic stream is done (0: do not wait)")
      ->capture_default_str();
  app.add_option("--steps", steps, "gradient steps")->check(CLI::Range(int64_t(1), int64_t(1) << 40))->capture_default_str();
  app.add_option("--batch-size", batch_size, "transitions per gradient step")->check(CLI::Range(1, 1 << 16))->capture_default_str();
  app.add_option("--seed", seed,
                 "seed of network init, noise and batch sampling; evaluation episode i resets with "
                 "nn::evaluation_seed(seed, i)")
      ->capture_default_str();
  app.add_option("--eval-every", eval_every, "evaluate every N gradient steps (and after the last)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--eval-episodes", eval_episodes, "deterministic episodes per evaluation")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--task", task_name, "evaluation task: hopper, halfcheetah or walker2d (default: the real stream's description)");
  app.add_option("--log-every", log_every, "write the training metrics to metrics.jsonl every N steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--poll-every", poll_every, "receive from the bus (without waiting) every N steps while training")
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
  app.add_option("--progress-every", progress_s, "seconds between progress lines on stderr")->capture_default_str();
  app.add_option("--td3bc-alpha", configs.td3bc.alpha, "TD3+BC: lambda = alpha / mean|Q|")->capture_default_str();
  app.add_option("--iql-tau", configs.iql.expectile, "IQL: expectile of the value regression")->capture_default_str();
  app.add_option("--iql-beta", configs.iql.beta, "IQL: inverse temperature of the advantage weights")->capture_default_str();
  app.add_option("--cql-alpha", configs.cql.cql_alpha, "CQL: weight of the conservative penalty")->capture_default_str();
  app.add_flag("--json", json, "print a JSON report as the last line of stdout");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help is a ParseError with exit code 0; every bad option is exit code 2, as every other error.
    return app.exit(e) == 0 ? 0 : 2;
  }
  bus_options.apply_logging();

  const learn::Algorithm algorithm = learn::parse_algorithm(algo_name);
  if (name.empty()) name = std::string("learn/") + learn::to_string(algorithm);
  if (run_dir.empty()) run_dir = "runs/" + name;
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
  if (synthetic_streams.empty()) synthetic_share = 0;

  // What the final report needs, filled as the run goes.
  std::string error;
  bool interrupted = false, trained = false;
  int64_t step = 0;
  double train_seconds = 0;
  std::vector<Evaluation> evaluations;
  std::vector<bus::StreamReport> reports;
  nn::Metrics last_metrics;
  std::string normalizer_source;
  std::optional<tasks::TaskId> task_id;
  learn::DimsCheck dims_check(streams);
  std::optional<learn::MixedReplay> replay;
  std::unique_ptr<nn::Learner> learner;
  auto real_seen = [&] { return replay ? uint64_t(replay->real().size()) : 0; };
  auto synthetic_seen = [&] { return replay ? uint64_t(replay->synthetic().size()) : 0; };

  std::unique_ptr<bus::Participant> participant;
  std::vector<std::unique_ptr<bus::StreamReader>> readers;
  std::optional<bus::StatusPublisher> status;
  bus::Writer<msg::LearnerReport> learner_reports;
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
  spdlog::info("{}: {} on stream '{}'{}{} ({})", name, learn::to_string(algorithm), real_stream,
               synthetic_streams.empty() ? "" : " + synthetic ",
               fmt::format("{}", fmt::join(synthetic_streams, ", ")), participant->config().describe());
  std::cout << "ready" << std::endl;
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

  const fs::path dir(run_dir);
  auto write_file = [&](const fs::path& path, const std::string& text) {
    std::ofstream out(path);
    out << text;
    if (!out) throw std::runtime_error("cannot write " + path.string());
  };
  auto config_json = [&] {
    nlohmann::json c{{"name", name},
                     {"algo", learn::to_string(algorithm)},
                     {"vendor", bus_options.vendor},
                     {"domain", bus_options.domain_id},
                     {"real_stream", real_stream},
                     {"synthetic_streams", synthetic_streams},
                     {"synthetic_share", synthetic_share},
                     {"min_real", min_real},
                     {"min_synthetic", min_synthetic},
                     {"steps", steps},
                     {"batch_size", batch_size},
                     {"seed", seed},
                     {"eval_every", eval_every},
                     {"eval_episodes", eval_episodes},
                     {"eval_seeds", "episode i resets with nn::evaluation_seed(seed, i)"},
                     {"task", task_id ? tasks::task_facts(*task_id).name : task_name},
                     {"log_every", log_every},
                     {"poll_every", poll_every},
                     {"run_dir", run_dir},
                     {"timeout", timeout_s},
                     {"writer_timeout", writer_timeout_s},
                     {"drain", drain_s},
                     {"description_grace", description_grace_s},
                     {"normalizer", normalizer_source},
                     {"obs_dim", replay ? replay->obs_dim() : 0},
                     {"action_dim", replay ? replay->act_dim() : 0},
                     {"algorithm_config", learn::config_json(algorithm, configs)}};
    if (task_id) {
      const auto ref = tasks::d4rl_reference_returns(*task_id);
      c["d4rl_reference_returns"] = {{"random", ref.random}, {"expert", ref.expert}};
    }
    return c;
  };

  // ---- Waiting for enough data ---------------------------------------------------------------
  const auto start = Clock::now();
  auto next_progress = start + to_ms(progress_s);
  std::optional<Clock::time_point> real_done_since;
  try {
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
          throw std::runtime_error(fmt::format("no transition arrived on stream '{}' within {} s (--timeout)", real_stream,
                                               timeout_s));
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
        next_progress += to_ms(progress_s);
      }
      status->running(fmt::format("waiting for data: {} real, {} synthetic", real_now, synthetic_seen()),
                      received_transitions, 0);
    }

    // ---- Set-up: task, dims, normalizer, learner ---------------------------------------------
    if (!interrupted) {
      ensure_replay();
      if (!replay || replay->real().size() == 0)
        throw std::runtime_error("no real transition of the real stream's dims arrived");
      const auto description = readers[0]->description();
      if (task_name.empty()) {
        if (!description || description->task.empty())
          throw std::runtime_error("no --task given and the real stream has no description naming one");
        task_name = description->task;
      }
      task_id = tasks::parse_task_id(task_name);
      const auto& facts = tasks::task_facts(*task_id);
      if (facts.observation_dim != replay->obs_dim() || facts.action_dim != replay->act_dim())
        throw std::runtime_error(fmt::format("stream '{}' has dims obs {} / action {}, task {} has {} / {}", real_stream,
                                             replay->obs_dim(), replay->act_dim(), facts.name, facts.observation_dim,
                                             facts.action_dim));
      nn::StateNormalizer normalizer = learn::real_stream_normalizer(description, replay->real(), normalizer_source);
      learner = learn::make_learner(algorithm, configs, seed, steps, replay->obs_dim(), replay->act_dim(),
                                    std::move(normalizer));
      fs::create_directories(dir);
      write_file(dir / "config.json", config_json().dump(2) + "\n");
      spdlog::info("training {} for {} steps on {} real + {} synthetic transitions so far (share {}); normalizer: {}; "
                   "task {}; run folder {}",
                   learn::to_string(algorithm), steps, real_seen(), synthetic_seen(), synthetic_share, normalizer_source,
                   facts.name, run_dir);
    }
  } catch (const std::exception& e) {
    error = e.what();
  }

  // ---- Training ------------------------------------------------------------------------------
  if (error.empty() && !interrupted) {
    try {
      const auto task = tasks::Task::make(*task_id);
      for (int i = 0; i < task->action_dim(); ++i)
        if (task->ctrl_low(i) != -1.0 || task->ctrl_high(i) != 1.0)
          throw std::runtime_error("task " + task->name() + ": actuator range is not [-1, 1], which max_action 1 assumes");
      tasks::Episode eval_episode(task);
      nn::EpisodeEnv<tasks::Episode> eval_env(eval_episode);
      std::ofstream metrics_file(dir / "metrics.jsonl");
      std::ofstream evaluations_file(dir / "evaluations.csv");
      evaluations_file << "step,return_mean,return_std,normalized,best_normalized,real_seen,synthetic_seen\n";
      nn::Rng sample_rng(seed ^ 0x6c6561726e5f7270ull);  // "learn_rp": batches, apart from the learner's own noise
      nn::Batch batch;
      double best = -std::numeric_limits<double>::infinity();
      const auto train_start = Clock::now();
      double eval_seconds = 0;
      int64_t progress_step = 0;
      auto progress_time = Clock::now();
      next_progress = Clock::now() + to_ms(progress_s);
      auto next_status = Clock::now(), last_poll = Clock::now();

      auto evaluate = [&] {
        const auto t0 = Clock::now();
        const nn::EvalResult r = nn::evaluate_policy(*learner, eval_env, eval_episodes, seed);
        const double score = tasks::d4rl_normalized_score(*task_id, r.return_mean);
        best = std::max(best, score);
        evaluations.push_back({step, r.return_mean, r.return_std, score, best, real_seen(), synthetic_seen()});
        evaluations_file << fmt::format("{},{:.6g},{:.6g},{:.6g},{:.6g},{},{}\n", step, r.return_mean, r.return_std,
                                        score, best, real_seen(), synthetic_seen())
                         << std::flush;
        metrics_file << nlohmann::json{{"kind", "eval"},
                                       {"step", step},
                                       {"time", now_utc()},
                                       {"return_mean", r.return_mean},
                                       {"return_std", r.return_std},
                                       {"length_mean", r.length_mean},
                                       {"normalized", score},
                                       {"best_normalized", best},
                                       {"real_seen", real_seen()},
                                       {"synthetic_seen", synthetic_seen()}}
                            .dump()
                     << "\n"
                     << std::flush;
        msg::LearnerReport report;
        report.learner = name;
        report.algorithm = learn::to_string(algorithm);
        report.step = uint64_t(step);
        report.real_seen = real_seen();
        report.synthetic_seen = synthetic_seen();
        report.eval_return_mean = float(r.return_mean);
        report.eval_return_std = float(r.return_std);
        report.normalized_score = float(score);
        report.best_normalized_score = float(best);
        for (const auto& [k, v] : last_metrics) {
          report.metric_names.push_back(k);
          report.metric_values.push_back(float(v));
        }
        learner_reports.write(report);
        eval_seconds += seconds_since(t0);
        spdlog::info("step {}: return {:.1f} +- {:.1f}, normalized score {:.1f} (best {:.1f}), {:.2f} s", step,
                     r.return_mean, r.return_std, score, best, seconds_since(t0));
      };
      auto detail = [&] {
        return evaluations.empty()
                   ? fmt::format("step {}/{}", step, steps)
                   : fmt::format("step {}/{}, score {:.1f} (best {:.1f})", step, steps, evaluations.back().normalized, best);
      };

      trained = true;
      std::cout << "training" << std::endl;  // for launchers and tests: the data wait is over
      while (step < steps) {
        if (g_stop) {
          interrupted = true;
          spdlog::warn("interrupted at step {}; writing the run folder", step);
          break;
        }
        // Every --poll-every steps, and at least every 50 ms for slow learners (CQL: ~10 steps/s),
        // so heartbeats and repairs keep flowing while it trains.
        if (step % poll_every == 0 || Clock::now() - last_poll > 50ms) {
          poll_all(0ms);
          last_poll = Clock::now();
          // The status is sent 4 times a second at most: build its text only then.
          if (Clock::now() >= next_status) {
            status->running(detail(), received_transitions, uint64_t(step));
            next_status = Clock::now() + 250ms;
          }
        }
        replay->sample(learner->normalizer(), batch_size, sample_rng, batch);
        last_metrics = learner->train_step(batch);
        ++step;
        if (step % log_every == 0) {
          nlohmann::json line{{"kind", "train"},          {"step", step},
                              {"time", now_utc()},        {"real_seen", real_seen()},
                              {"synthetic_seen", synthetic_seen()}, {"synthetic_in_batch", replay->synthetic_in_batch(batch_size)}};
          for (const auto& [k, v] : last_metrics) line[k] = finite_or(v, 0.0);
          metrics_file << line.dump() << "\n";
        }
        if (step % eval_every == 0 || step == steps) evaluate();
        if (Clock::now() > next_progress) {
          const double rate = (step - progress_step) / seconds_since(progress_time);
          spdlog::info("step {}/{} ({:.0f} steps/s), received {} real + {} synthetic{}", step, steps, rate, real_seen(),
                       synthetic_seen(),
                       evaluations.empty() ? "" : fmt::format(", score {:.1f} (best {:.1f})", evaluations.back().normalized, best));
          progress_step = step;
          progress_time = Clock::now();
          next_progress = progress_time + to_ms(progress_s);
        }
      }
      train_seconds = seconds_since(train_start) - eval_seconds;
      if (interrupted && step > 0 && (evaluations.empty() || evaluations.back().step != step)) evaluate();
      learner->save((dir / "policy.ckpt").string());
    } catch (const std::exception& e) {
      error = e.what();
    }
  }

  // ---- Closing the streams -------------------------------------------------------------------
  try {
    if (error.empty() && !interrupted) {
      const auto drain_start = Clock::now();
      if (!all_done()) spdlog::info("training done; receiving up to {} s more until every stream is done", drain_s);
      while (!all_done() && seconds_since(drain_start) < drain_s && !g_stop) poll_all(20ms);
      // Tell every writer it may stop; bounded so a vanished writer cannot hold us.
      const auto settle_deadline = Clock::now() + 5s;
      std::vector<bool> settled(readers.size(), false);
      // A stream that is not done has nothing to acknowledge.
      for (size_t s = 0; s < readers.size(); ++s) settled[s] = !readers[s]->done();
      while (Clock::now() < settle_deadline && std::find(settled.begin(), settled.end(), false) != settled.end() && !g_stop)
        for (size_t s = 0; s < readers.size(); ++s)
          if (!settled[s]) settled[s] = readers[s]->settle(20ms);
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
  const bool complete = error.empty() && clean && !interrupted && step == steps;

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
      const auto description = readers[0]->description();
      const std::string real_data = description && !description->dataset.empty()
                                        ? fmt::format("{} '{}'", real_stream, description->dataset)
                                        : real_stream;
      const std::string data = synthetic_streams.empty()
                                   ? real_data + " only"
                                   : fmt::format("{} + {} (share {})", real_data, fmt::join(synthetic_streams, ", "),
                                                 synthetic_share);
      learn::draw_learning_curve((dir / "learning_curve.png").string(),
                                 fmt::format("{} on {}: {} ({})", learn::to_string(algorithm),
                                             task_id ? tasks::task_facts(*task_id).name : task_name, data, name),
                                 points);
    }
  } catch (const std::exception& e) {
    if (error.empty()) error = std::string("writing the run folder: ") + e.what();
  }

  const double rate = train_seconds > 0 ? double(step) / train_seconds : 0.0;
  if (!error.empty()) {
    spdlog::error("{}", error);
    status->failed(error);
  } else if (interrupted) {
    status->failed(fmt::format("interrupted at step {}/{}", step, steps));
  } else {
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
  spdlog::info("{}: {} steps at {:.0f} steps/s; received {} real + {} synthetic transitions; {}", name, step, rate,
               real_seen(), synthetic_seen(), complete ? "complete" : "NOT complete");

  if (json) {
    nlohmann::json j{{"name", name},
                     {"algo", learn::to_string(algorithm)},
                     {"vendor", bus_options.vendor},
                     {"task", task_id ? tasks::task_facts(*task_id).name : task_name},
                     {"real_received", real_seen()},
                     {"synthetic_received", synthetic_seen()},
                     {"steps", step},
                     {"steps_per_s", rate},
                     {"last_score", evaluations.empty() ? 0.0 : finite_or(evaluations.back().normalized, 0.0)},
                     {"best_score", evaluations.empty() ? 0.0 : finite_or(evaluations.back().best_normalized, 0.0)},
                     {"last_return_mean", evaluations.empty() ? 0.0 : finite_or(evaluations.back().return_mean, 0.0)},
                     {"last_return_std", evaluations.empty() ? 0.0 : finite_or(evaluations.back().return_std, 0.0)},
                     {"run_dir", run_dir},
                     {"streams", streams_json},
                     {"interrupted", interrupted},
                     {"error", error},
                     {"complete", complete}};
    j["evaluations"] = nlohmann::json::array();
    for (const auto& e : evaluations)
      j["evaluations"].push_back({{"step", e.step}, {"score", finite_or(e.normalized, 0.0)}, {"return_mean", finite_or(e.return_mean, 0.0)}});
    std::cout << j.dump() << std::endl;
  }
  if (!error.empty()) return 2;
  return complete ? 0 : 1;
}
