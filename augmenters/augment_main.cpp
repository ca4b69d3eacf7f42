// hipode-augment: learns a method's models (HIPODE by default, or CABI, Repeat, state noise:
// augmenters/method.cpp) on one shard of a dataset and makes synthetic transitions from it
// (augmenters/README.md). The stage is augment::AugmenterStage
// (augmenters/stage/augmenter_stage.hpp); this file parses its options and runs it.
//   online : subscribes to a dataset stream (--stream), keeps the episodes of its shard
//            (episode_id % shards == shard), publishes on --out-stream with full accounting;
//   offline: --in FILE (D4RL HDF5), writes --out-file (D4RL HDF5), optionally publishes too.
// Exit code: 0 done; 1 input incomplete, readers missing or interrupted (the checkpoint is kept);
// 2 error.
#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>

#include "bus/cli.hpp"
#include "hipode/hipode_augmenter.hpp"
#include "runtime/announce.hpp"
#include "runtime/build_stamp.hpp"
#include "runtime/process_setup.hpp"
#include "stage/augmenter_stage.hpp"

using namespace hipode;

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Synthetic-data augmenter. HIPODE (the default) learns a CVAE p(s'|s), a value V(s) with negative samples,\n"
      "inverse, forward, reward and termination models on one shard of a dataset, and makes synthetic transitions\n"
      "(argmax-V candidates that pass the forward check); --method picks another method (CABI: bidirectional\n"
      "rollouts kept where both directions agree). Online (--stream) or offline (--in FILE). See augmenters/README.md."};
  app.set_version_flag("--version", hipode::runtime::version_text("hipode-augment"));
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  augment::AugmenterStageConfig sc;
  augment::MethodOptions& mo = sc.options;
  // HIPODE's own options, bound here for their defaults in --help; the ones given become the
  // method's settings (hipode/hipode_method.cpp names them as these flags).
  augment::HipodeConfig c;
  std::string selection = "argmax-value", negatives = "gaussian", value_target = "return", reward = "learned",
              termination = "learned";
  std::vector<std::string> method_settings;
  bool json = false, no_forward_check = false;

  app.add_option("--in", sc.in_file, "offline: D4RL HDF5 file to learn from (instead of --stream)");
  app.add_option("--stream", sc.in_stream, "online: dataset stream to subscribe to")->capture_default_str();
  app.add_option("--input-writers", sc.input_writers, "writers of the input stream (0: from its description)")
      ->capture_default_str();
  app.add_option("--input-timeout", sc.input_timeout_s, "seconds to wait for the whole input stream")->capture_default_str();
  bus::add_writer_timeout_option(app, sc.writer_timeout_s);
  app.add_option("--shard", sc.shard, "this process's shard k: episodes with id % shards == k")->capture_default_str();
  app.add_option("--shards", sc.shards, "number of augmenter shards N")->capture_default_str()->check(CLI::Range(1u, 4096u));
  app.add_option("--out-stream", sc.out_stream, "stream to publish synthetic transitions on (online default: synthetic)");
  app.add_option("--out-file", sc.out_file, "D4RL HDF5 file to write the synthetic transitions to");
  bus::add_run_dir_option(app, sc.run_dir, "runs/augment/shard<k>");
  app.add_option("--name", sc.name, "this component's name on the bus (default augment/shard<k>)");
  app.add_option("--task", sc.task_name, "task for --reward/--termination task (default: the dataset's)");
  app.add_flag("--fresh", sc.fresh, "ignore an existing checkpoint in the run folder and start over");
  app.add_option("--checkpoint-every", sc.checkpoint_every, "gradient steps between checkpoints")->capture_default_str();
  app.add_option("--batch", sc.batch, "transitions per published batch")->capture_default_str()->check(CLI::Range(1u, 65536u));
  bus::add_expect_readers_options(app, sc.expect_readers, sc.linger_s);
  bus::add_rate_option(app, sc.publish_rate, "--publish-rate");
  bus::add_replay_capacity_option(app, sc.replay_capacity);
  app.add_flag("--json", json, "print a JSON summary as the last line of stdout");
  // Every method's training options, then HIPODE's own (defaults and reasons: hipode_augmenter.hpp,
  // cabi/cabi.cpp, augmenters/README.md).
  auto* g = app.add_option_group("method", "the method and its training");
  std::string methods_help = "the method:";
  for (const auto& e : augment::registered_methods()) methods_help += "\n  " + e.name + ": " + e.help;
  g->add_option("--method", sc.method, methods_help)->capture_default_str();
  g->add_option("--method-option", method_settings,
                "KEY=VALUE, a setting of the method (repeatable; a wrong KEY lists the method's settings)");
  g->add_option("--reward", reward, "learned (R(s,a,s')) or task (the task's rule, velocity proxy)")->capture_default_str();
  g->add_option("--termination", termination, "learned (T(s')) or task (the task's health rule)")->capture_default_str();
  g->add_option("--train-steps", mo.train_steps, "gradient steps of every model")->capture_default_str();
  g->add_option("--batch-size", mo.batch_size, "training batch size")->capture_default_str();
  g->add_option("--seed", mo.seed, "seed of initialisation, batches, noise")->capture_default_str();
  g->add_option("--holdout-fraction", mo.holdout_fraction, "real transitions held out of training (thresholds, errors)")
      ->capture_default_str();
  g->add_option("--per-state", mo.per_state, "synthetic transitions started from each state")->capture_default_str();
  g->add_option("--horizon", mo.horizon, "steps per synthetic rollout (1: one step from dataset states)")
      ->capture_default_str();
  auto* m = app.add_option_group("HIPODE", "HIPODE's options (--method hipode, repeat, state-noise)");
  m->add_option("--selection", selection, "argmax-value (HIPODE) or random (the NoV baseline)")->capture_default_str();
  m->add_flag("--no-forward-check", no_forward_check, "keep every selected candidate (baseline)");
  m->add_option("--candidates", c.candidates, "K: next-state candidates per state")->capture_default_str();
  m->add_option("--cvae-hidden", c.cvae_hidden, "CVAE hidden sizes (BCQ: 750 750)")->capture_default_str()->delimiter(',');
  m->add_option("--latent-dim", c.latent_dim, "CVAE latent size (0: 2 x obs dim)")->capture_default_str();
  m->add_option("--cvae-kl-weight", c.cvae_kl_weight, "CVAE KL weight")->capture_default_str();
  m->add_option("--prior-clip", c.prior_clip, "latent clip at sampling time")->capture_default_str();
  m->add_option("--value-hidden", c.value_hidden, "V hidden sizes")->capture_default_str()->delimiter(',');
  m->add_option("--value-target", value_target, "V's regression target: return (return-to-go of the data) or td (POR)")
      ->capture_default_str();
  m->add_option("--discount", c.discount, "discount of V's target (return-to-go or TD)")->capture_default_str();
  m->add_option("--expectile", c.expectile, "expectile of V's regression")->capture_default_str();
  m->add_option("--negatives", negatives, "negative samples: gaussian, uniform or none")->capture_default_str();
  m->add_option("--negative-scale", c.negative_scale, "negative sample spread, in state std units")->capture_default_str();
  m->add_option("--negative-weight", c.negative_weight, "L2 penalty weight on V(negatives)")->capture_default_str();
  m->add_option("--inverse-hidden", c.inverse_hidden, "inverse dynamics hidden sizes (POR: 1024 1024)")
      ->capture_default_str()->delimiter(',');
  m->add_option("--forward-members", c.forward_members, "forward ensemble size")->capture_default_str();
  m->add_option("--forward-hidden", c.forward_hidden, "forward model hidden sizes")->capture_default_str()->delimiter(',');
  m->add_option("--forward-quantile", c.forward_quantile, "forward-check threshold: quantile of held-out error")
      ->capture_default_str();
  m->add_option("--state-noise-scale", c.state_noise_scale, "state-noise baseline: noise std in state std units")
      ->capture_default_str();
  app.add_flag("--publish-offline", sc.publish_offline, "offline mode: also publish on --out-stream");
  CLI11_PARSE(app, argc, argv);
  bus_options.apply_logging();
  if (sc.method == "noise" || sc.method == "s4rl") sc.method = "state-noise";  // the old spellings
  if (!augment::is_registered_method(sc.method)) {
    spdlog::error("unknown method '{}' ({})", sc.method, augment::method_names());
    return 2;
  }
  const bool hipode_family = sc.method == "hipode" || sc.method == "repeat" || sc.method == "state-noise";
  try {
    mo.reward = augment::parse_source(reward);
    mo.termination = augment::parse_source(termination);
    // A HIPODE flag given becomes the setting of its name; with another method it is an error,
    // not silently ignored.
    for (const CLI::Option* opt : m->get_options()) {
      if (opt->count() == 0) continue;
      const std::string key = opt->get_lnames().front();
      if (!hipode_family)
        throw std::invalid_argument(fmt::format("--{} is a HIPODE option; --method {} takes --method-option KEY=VALUE "
                                                "(give a wrong KEY to list them)",
                                                key, sc.method));
      if (key == "no-forward-check") {
        mo.settings.emplace_back("forward-check", "false");
        continue;
      }
      std::string value;
      for (const std::string& r : opt->results()) value += (value.empty() ? "" : ",") + r;
      mo.settings.emplace_back(key, value);
    }
    for (const std::string& kv : method_settings) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0)
        throw std::invalid_argument("--method-option " + kv + ": give KEY=VALUE");
      mo.settings.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  if (const std::string problem = sc.resolve(); !problem.empty()) {
    spdlog::error("{}", problem);
    return 2;
  }
  runtime::stop_on_signals();

  std::unique_ptr<bus::Participant> participant;
  std::unique_ptr<augment::AugmenterStage> stage;
  try {
    if (sc.needs_bus()) participant = bus::make_participant(bus_options.config(sc.name));
    stage = std::make_unique<augment::AugmenterStage>(sc, participant.get());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  const augment::AugmenterStageResult result =
      stage->run(runtime::stop_requested(), [&] { runtime::announce(json, "ready"); });
  if (json && !result.diagnostics.is_null()) std::cout << result.diagnostics.dump() << std::endl;
  return result.exit_code;
}
