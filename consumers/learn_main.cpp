// hipode-learn: an offline RL learner (TD3+BC, IQL or CQL) fed by the bus or by files; the stage is
// learn::LearnerStage (consumers/learn/learner_stage.hpp), this file parses its options and runs it.
// The training itself is learn::TrainingRun (checkpointed; the same command resumes a stopped run
// bit-identically).
// Run folder: config.json, metrics.jsonl, evaluations.csv, learning_curve.png, checkpoint.ckpt,
// policy.ckpt, streams.json.
// Exit code: 0 trained with every stream complete and clean; 1 trained (or was interrupted) with a
// stream incomplete or rejected batches, the report says which; 2 error (options, no data before
// --timeout, dims of the real data unlike the task's).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>

#include "bus/cli.hpp"
#include "learn/learner_setup.hpp"
#include "learn/learner_stage.hpp"
#include "runtime/announce.hpp"
#include "runtime/build_stamp.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;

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
  app.set_version_flag("--version", hipode::runtime::version_text("hipode-learn"));
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  learn::LearnerStageConfig c;
  learn::TrainingConfig& tc = c.training;
  std::string algo_name, run_dir;
  bool json = false;
  app.add_option("--algo", algo_name, "td3bc, iql or cql")
      ->required()
      ->check(CLI::IsMember({"td3bc", "iql", "cql"}));
  app.add_option("--name", c.name, "this learner's name on the bus and in reports (default: learn/<algo>)");
  app.add_option("--real-stream", c.real_stream, "the real data's stream")->capture_default_str();
  app.add_option("--synthetic-stream", c.synthetic_streams, "a synthetic stream; repeat for several (none: real data only)");
  app.add_option("--real-file", c.real_file, "train on this D4RL HDF5 file instead of the real stream (no bus)");
  app.add_option("--synthetic-file", c.synthetic_files, "with --real-file: a synthetic D4RL file; repeat for several");
  app.add_option("--synthetic-share", c.synthetic_share,
                 "synthetic samples per batch: round(share * batch size), 0 while no synthetic data arrived")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--synthetic-amount", c.synthetic_amount,
                 "keep round(amount x real transitions) synthetic ones, a subsample fixed by the data (needs every "
                 "stream complete at the start, or files; fewer is an error; 0: all)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--min-real", c.min_real,
                 "start training at this many real transitions (0: once the real stream is complete)")
      ->capture_default_str();
  app.add_option("--min-synthetic", c.min_synthetic,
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
  app.add_option("--task", c.task_name, "evaluation task: hopper, halfcheetah or walker2d (default: the real data's description)");
  app.add_option("--log-every", tc.log_every, "write the training metrics to metrics.jsonl every N steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--poll-every", tc.poll_every, "receive from the bus (without waiting) every N steps while training")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  bus::add_run_dir_option(app, run_dir, "runs/<name>, i.e. runs/learn/<algo> for the default name");
  app.add_option("--timeout", c.timeout_s,
                 "give up if no real transition arrived in this many seconds (exit 2); with some, start training anyway")
      ->capture_default_str();
  bus::add_writer_timeout_option(app, c.writer_timeout_s);
  app.add_option("--drain", c.drain_s, "after training, keep receiving up to this many seconds until every stream is done")
      ->capture_default_str();
  app.add_option("--description-grace", c.description_grace_s,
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

  tc.algorithm = learn::parse_algorithm(algo_name);
  tc.run_dir = run_dir;
  if (const std::string problem = c.resolve(); !problem.empty()) {
    spdlog::error("{}", problem);
    return 2;
  }
  c.vendor = bus_options.vendor;
  c.domain_id = bus_options.domain_id;

  std::unique_ptr<bus::Participant> participant;
  std::unique_ptr<learn::LearnerStage> stage;
  try {
    if (!c.from_files()) participant = bus::make_participant(bus_options.config(c.name));
    stage = std::make_unique<learn::LearnerStage>(c, participant.get());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  runtime::announce(json, "ready");
  runtime::stop_on_signals();
  const learn::LearnerStageResult result =
      stage->run(runtime::stop_requested(), [&] { runtime::announce(json, "training"); });
  if (json) std::cout << result.report.dump() << std::endl;
  return result.exit_code;
}
