#include "learn/training_run.hpp"

#include <spdlog/spdlog.h>
#include <xxhash.h>

#include <bit>
#include <chrono>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "nn/learners/environment.hpp"

namespace hipode::learn {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

namespace {

constexpr const char* kEvaluationsHeader =
    "step,return_mean,return_std,normalized,best_normalized,real_seen,synthetic_seen\n";

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// A finite number for JSON (nlohmann writes NaN as null, which readers then trip over).
double finite_or(double v, double fallback) { return std::isfinite(v) ? v : fallback; }

// Doubles travel through the checkpoint's int64 records bit for bit.
std::int64_t bits(double v) { return std::bit_cast<std::int64_t>(v); }
double from_bits(std::int64_t v) { return std::bit_cast<double>(v); }

void save_evaluations(nn::CheckpointWriter& w, const std::vector<Evaluation>& evaluations) {
  w.add_int("run.evaluations", std::int64_t(evaluations.size()));
  for (std::size_t i = 0; i < evaluations.size(); ++i) {
    const Evaluation& e = evaluations[i];
    const std::string p = "run.evaluation." + std::to_string(i) + ".";
    w.add_int(p + "step", e.step);
    w.add_int(p + "return_mean", bits(e.return_mean));
    w.add_int(p + "return_std", bits(e.return_std));
    w.add_int(p + "length_mean", bits(e.length_mean));
    w.add_int(p + "normalized", bits(e.normalized));
    w.add_int(p + "best_normalized", bits(e.best_normalized));
    w.add_int(p + "real_seen", std::int64_t(e.real_seen));
    w.add_int(p + "synthetic_seen", std::int64_t(e.synthetic_seen));
  }
}

std::vector<Evaluation> load_evaluations(const nn::CheckpointReader& r) {
  std::vector<Evaluation> evaluations(std::size_t(r.read_int("run.evaluations")));
  for (std::size_t i = 0; i < evaluations.size(); ++i) {
    Evaluation& e = evaluations[i];
    const std::string p = "run.evaluation." + std::to_string(i) + ".";
    e.step = r.read_int(p + "step");
    e.return_mean = from_bits(r.read_int(p + "return_mean"));
    e.return_std = from_bits(r.read_int(p + "return_std"));
    e.length_mean = from_bits(r.read_int(p + "length_mean"));
    e.normalized = from_bits(r.read_int(p + "normalized"));
    e.best_normalized = from_bits(r.read_int(p + "best_normalized"));
    e.real_seen = std::uint64_t(r.read_int(p + "real_seen"));
    e.synthetic_seen = std::uint64_t(r.read_int(p + "synthetic_seen"));
  }
  return evaluations;
}

// Opens `path` for appending after cutting it to `size` bytes (a resumed run drops what the
// killed one wrote after its checkpoint); size 0 starts it over.
std::ofstream open_at(const fs::path& path, std::uintmax_t size) {
  if (size > 0) {
    if (!fs::exists(path) || fs::file_size(path) < size)
      throw std::runtime_error(path.string() + " is shorter than its checkpoint says (" + std::to_string(size) +
                               " bytes): the run folder was changed; start over with --fresh");
    fs::resize_file(path, size);
  }
  std::ofstream out(path, size > 0 ? std::ios::app : std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write " + path.string());
  return out;
}

}  // namespace

TrainingRun::TrainingRun(TrainingConfig config, MixedReplay& replay, nn::StateNormalizer normalizer)
    : config_(std::move(config)), replay_(replay) {
  if (config_.checkpoint_every <= 0) config_.checkpoint_every = config_.eval_every;
  learner_ = make_learner(config_.algorithm, config_.configs, config_.seed, config_.steps, replay_.obs_dim(),
                          replay_.act_dim(), std::move(normalizer));
}

std::uint64_t TrainingRun::settings_digest() const {
  const nlohmann::json settings{{"algorithm", config_json(config_.algorithm, config_.configs)},
                                {"seed", config_.seed},
                                {"steps", config_.steps},
                                {"batch_size", config_.batch_size},
                                {"eval_every", config_.eval_every},
                                {"eval_episodes", config_.eval_episodes},
                                {"log_every", config_.log_every},
                                {"synthetic_share", replay_.synthetic_share()},
                                {"task", tasks::task_facts(config_.task).name}};
  const std::string text = settings.dump();
  XXH3_state_t* state = XXH3_createState();
  XXH3_64bits_reset(state);
  XXH3_64bits_update(state, text.data(), text.size());
  const nn::StateNormalizer& n = learner_->normalizer();
  XXH3_64bits_update(state, n.mean.data(), std::size_t(n.mean.size()) * sizeof(float));
  XXH3_64bits_update(state, n.std.data(), std::size_t(n.std.size()) * sizeof(float));
  const std::uint64_t digest = XXH3_64bits_digest(state);
  XXH3_freeState(state);
  return digest;
}

TrainingOutcome TrainingRun::run(const Hooks& hooks) {
  const TrainingConfig& c = config_;
  const fs::path checkpoint_path = c.run_dir / "checkpoint.ckpt";
  const auto task = tasks::Task::make(c.task);
  for (int i = 0; i < task->action_dim(); ++i)
    if (task->ctrl_low(i) != -1.0 || task->ctrl_high(i) != 1.0)
      throw std::runtime_error("task " + task->name() + ": actuator range is not [-1, 1], which max_action 1 assumes");
  tasks::Episode eval_episode(task);
  nn::EpisodeEnv<tasks::Episode> eval_env(eval_episode);
  nn::Rng sample_rng(c.seed ^ 0x6c6561726e5f7270ull);  // "learn_rp": batches, apart from the learner's own noise
  const std::uint64_t settings = settings_digest(), data = replay_.content_digest();

  TrainingOutcome out;
  std::int64_t step = 0;
  double best = -std::numeric_limits<double>::infinity();
  std::uintmax_t metrics_bytes = 0, evaluations_bytes = 0;
  fs::create_directories(c.run_dir);
  if (!c.fresh && fs::exists(checkpoint_path)) {
    const nn::CheckpointReader reader(checkpoint_path.string());
    if (std::uint64_t(reader.read_int("run.settings")) != settings)
      throw std::runtime_error(checkpoint_path.string() +
                               " is of a run with other settings (algorithm, seed, steps, batch, evaluation, share, "
                               "normalizer); use another --run-dir, or --fresh to start over");
    if (std::uint64_t(reader.read_int("run.data")) != data)
      throw std::runtime_error(checkpoint_path.string() +
                               " is of a run on other data (a learner that started before its streams were complete "
                               "cannot resume: its data depended on arrival); use --fresh to start over");
    learner_->load_from(reader, "learner.");
    nn::load_rng(reader, "run.sample_rng", sample_rng);
    step = reader.read_int("run.step");
    out.evaluations = load_evaluations(reader);
    if (!out.evaluations.empty()) best = out.evaluations.back().best_normalized;
    out.train_seconds = double(reader.read_int("run.train_ms")) / 1000;
    out.eval_seconds = double(reader.read_int("run.eval_ms")) / 1000;
    metrics_bytes = std::uintmax_t(reader.read_int("run.metrics_bytes"));
    evaluations_bytes = std::uintmax_t(reader.read_int("run.evaluations_bytes"));
    out.resumed_from = step;
    spdlog::info("resuming from {} at step {}/{}", checkpoint_path.string(), step, c.steps);
  }
  std::ofstream metrics_file = open_at(c.run_dir / "metrics.jsonl", metrics_bytes);
  std::ofstream evaluations_file = open_at(c.run_dir / "evaluations.csv", evaluations_bytes);
  if (evaluations_bytes == 0) evaluations_file << kEvaluationsHeader << std::flush;

  double train_seconds = 0, eval_seconds = 0;  // this incarnation's
  auto save_checkpoint = [&] {
    metrics_file.flush();
    evaluations_file.flush();
    nn::CheckpointWriter writer;
    writer.add_int("run.settings", std::int64_t(settings));
    writer.add_int("run.data", std::int64_t(data));
    writer.add_int("run.step", step);
    writer.add_int("run.train_ms", std::int64_t((out.train_seconds + train_seconds) * 1000));
    writer.add_int("run.eval_ms", std::int64_t((out.eval_seconds + eval_seconds) * 1000));
    writer.add_int("run.metrics_bytes", std::int64_t(fs::file_size(c.run_dir / "metrics.jsonl")));
    writer.add_int("run.evaluations_bytes", std::int64_t(fs::file_size(c.run_dir / "evaluations.csv")));
    nn::save_rng(writer, "run.sample_rng", sample_rng);
    save_evaluations(writer, out.evaluations);
    learner_->save_to(writer, "learner.");
    writer.write(checkpoint_path.string());
  };

  auto evaluate = [&] {
    const auto t0 = Clock::now();
    const nn::EvalResult r = nn::evaluate_policy(*learner_, eval_env, c.eval_episodes, c.seed);
    const double score = tasks::d4rl_normalized_score(c.task, r.return_mean);
    best = std::max(best, score);
    const Evaluation e{step, r.return_mean, r.return_std, r.length_mean, score, best, replay_.real().size(),
                       replay_.synthetic().size()};
    out.evaluations.push_back(e);
    evaluations_file << fmt::format("{},{:.6g},{:.6g},{:.6g},{:.6g},{},{}\n", step, r.return_mean, r.return_std, score,
                                    best, e.real_seen, e.synthetic_seen)
                     << std::flush;
    metrics_file << nlohmann::json{{"kind", "eval"},
                                   {"step", step},
                                   {"return_mean", r.return_mean},
                                   {"return_std", r.return_std},
                                   {"length_mean", r.length_mean},
                                   {"normalized", score},
                                   {"best_normalized", best},
                                   {"real_seen", e.real_seen},
                                   {"synthetic_seen", e.synthetic_seen}}
                        .dump()
                 << "\n"
                 << std::flush;
    if (hooks.on_evaluation) hooks.on_evaluation(e, out.last_metrics);
    eval_seconds += seconds_since(t0);
    spdlog::info("step {}: return {:.1f} +- {:.1f}, normalized score {:.1f} (best {:.1f}), {:.2f} s", step,
                 r.return_mean, r.return_std, score, best, seconds_since(t0));
  };

  nn::Batch batch;
  const auto start = Clock::now();
  auto last_poll = Clock::now(), progress_time = Clock::now();
  auto next_progress = progress_time + std::chrono::milliseconds(int64_t(c.progress_seconds * 1000));
  std::int64_t progress_step = step;
  while (step < c.steps) {
    if (hooks.stop && hooks.stop->load()) {
      out.interrupted = true;
      break;
    }
    // Every poll_every steps, and at least every 50 ms for slow learners (CQL: ~10 steps/s),
    // so heartbeats and repairs keep flowing while it trains.
    if (hooks.between_steps && (step % c.poll_every == 0 || Clock::now() - last_poll > 50ms)) {
      hooks.between_steps(step);
      last_poll = Clock::now();
    }
    replay_.sample(learner_->normalizer(), c.batch_size, sample_rng, batch);
    out.last_metrics = learner_->train_step(batch);
    ++step;
    if (step % c.log_every == 0) {
      nlohmann::json line{{"kind", "train"},
                          {"step", step},
                          {"real_seen", replay_.real().size()},
                          {"synthetic_seen", replay_.synthetic().size()},
                          {"synthetic_in_batch", replay_.synthetic_in_batch(c.batch_size)}};
      for (const auto& [k, v] : out.last_metrics) line[k] = finite_or(v, 0.0);
      metrics_file << line.dump() << "\n";
    }
    if (step % c.eval_every == 0 || step == c.steps) evaluate();
    if (step % c.checkpoint_every == 0 || step == c.steps) {
      train_seconds = seconds_since(start) - eval_seconds;
      save_checkpoint();
    }
    if (Clock::now() > next_progress) {
      const double rate = double(step - progress_step) / seconds_since(progress_time);
      spdlog::info("step {}/{} ({:.0f} steps/s), {} real + {} synthetic transitions{}", step, c.steps, rate,
                   replay_.real().size(), replay_.synthetic().size(),
                   out.evaluations.empty() ? ""
                                           : fmt::format(", score {:.1f} (best {:.1f})",
                                                         out.evaluations.back().normalized, best));
      progress_step = step;
      progress_time = Clock::now();
      next_progress = progress_time + std::chrono::milliseconds(int64_t(c.progress_seconds * 1000));
    }
  }
  train_seconds = seconds_since(start) - eval_seconds;
  if (out.interrupted) {
    // The checkpoint first, so the evaluation below (a look at where it stopped) is cut again on resume.
    spdlog::warn("interrupted at step {}; checkpoint written, the same command resumes", step);
    save_checkpoint();
    if (step > 0 && (out.evaluations.empty() || out.evaluations.back().step != step)) evaluate();
  }
  learner_->save((c.run_dir / "policy.ckpt").string());
  out.steps_done = step;
  out.train_seconds += train_seconds;
  out.eval_seconds += eval_seconds;
  return out;
}

}  // namespace hipode::learn
