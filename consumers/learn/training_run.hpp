// The training part of hipode-learn as a class: a learner trained on a MixedReplay for a number
// of gradient steps, evaluated in the MuJoCo task, with its run folder's metrics.jsonl,
// evaluations.csv, checkpoint.ckpt and policy.ckpt. Where the data comes from (the bus or files)
// is the caller's business; the caller may receive more data between steps (Hooks::between_steps).
//
// Checkpoints hold everything a step depends on: the learner (networks, Adam, its RNG, step
// count), the batch sampler's RNG, the evaluation history and how far the two text files had
// got. A run started again on the same data with the same settings resumes from the last
// checkpoint and ends bit-identical to an uninterrupted run; other data or settings are refused.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "learn/learner_setup.hpp"
#include "learn/mixed_replay.hpp"
#include "tasks/task.hpp"

namespace hipode::learn {

struct TrainingConfig {
  Algorithm algorithm = Algorithm::Td3Bc;
  AlgorithmConfigs configs;
  std::uint64_t seed = 0;             // learner init and noise; batch sampling; evaluation resets
  std::int64_t steps = 1'000'000;     // gradient steps
  int batch_size = 256;
  std::int64_t eval_every = 5000;     // and after the last step
  int eval_episodes = 10;
  std::int64_t log_every = 1000;      // a train line in metrics.jsonl every N steps
  std::int64_t checkpoint_every = 0;  // 0: at every evaluation
  int poll_every = 20;                // Hooks::between_steps every N steps (and at least every 50 ms)
  double progress_seconds = 5;        // a progress line on the log
  tasks::TaskId task = tasks::TaskId::kHopper;
  std::filesystem::path run_dir;
  bool fresh = false;                 // ignore a checkpoint in run_dir
};

struct Evaluation {
  std::int64_t step = 0;
  double return_mean = 0, return_std = 0, length_mean = 0, normalized = 0, best_normalized = 0;
  std::uint64_t real_seen = 0, synthetic_seen = 0;
};

struct TrainingOutcome {
  std::int64_t steps_done = 0;
  std::int64_t resumed_from = 0;      // the checkpoint's step, 0 for a fresh start
  bool interrupted = false;
  double train_seconds = 0;           // gradient steps only, over every incarnation of the run
  double eval_seconds = 0;
  std::vector<Evaluation> evaluations;
  nn::Metrics last_metrics;
};

class TrainingRun {
 public:
  struct Hooks {
    // Between gradient steps (see TrainingConfig::poll_every): e.g. receive from the bus.
    std::function<void(std::int64_t step)> between_steps;
    // After each evaluation, with the last training metrics: e.g. publish a LearnerReport.
    std::function<void(const Evaluation&, const nn::Metrics&)> on_evaluation;
    const std::atomic<bool>* stop = nullptr;  // set: checkpoint, evaluate once more, return
  };

  // `replay` must be able to sample; it may grow during run() (streaming) but then a resumed
  // run is refused, since its data at the start differ. `normalizer` is the run's state normalizer.
  TrainingRun(TrainingConfig config, MixedReplay& replay, nn::StateNormalizer normalizer);

  // Trains from step 0, or from run_dir/checkpoint.ckpt. Throws std::runtime_error (a checkpoint
  // of other settings or data, files it cannot write).
  TrainingOutcome run(const Hooks& hooks);

  const TrainingConfig& config() const { return config_; }
  // 64-bit identity of every setting a step depends on (the checkpoint refuses others).
  std::uint64_t settings_digest() const;

 private:
  TrainingConfig config_;
  MixedReplay& replay_;
  std::unique_ptr<nn::Learner> learner_;
};

}  // namespace hipode::learn
