// hipode-collect: rolls a policy in a task and writes the transitions as a D4RL-format HDF5
// file and/or publishes them on the bus. Deterministic by --seed: episode i starts from
// reset seed number i of a generator seeded by --seed, the random policy draws from its own
// generator seeded by --seed.
// Policies:
//   random          uniform actions in the control range (D4RL's "random" behaviour)
//   actor:<file>    the deterministic actor of a TD3+BC checkpoint (common/nn records
//                   "actor.values" and "normalizer"; --actor-hidden must match its layers)
// A new policy kind is one more branch in actors::make_policy() (common/actors/policies.cpp).
// The stage is collect::CollectorStage (producers/collect/collector_stage.hpp); this file parses
// its options and runs it.
// Segments (--segment, repeatable): one run collects several policies one after the other,
// e.g. a medium-replay-like file (random, then weaker, then medium actors with noise):
//   --segment policy=random,steps=20000
//   --segment policy=actor:deploy/behaviour/hopper/actor-s00120000.ckpt,steps=40000,noise=0.3,sample=1
// keys: policy (as --policy), steps, noise (std of Gaussian noise added to every action, then
// clipped to the control range), sample (1: the actor file's tanh-Gaussian policy is sampled,
// as SAC explored; needs a hipode-train-behaviour actor file), name (a label for the metadata).
// Episodes never span segments: the episode running at a segment's end is cut off there and
// its last row marked as a time-out (the last segment's last episode keeps no flag, as D4RL's
// files end). Segment k > 0 draws its policy and noise from generators seeded by (--seed, k);
// episode resets continue the one sequence of reset seeds over all segments.
// Exit code: 0 done, 1 bad arguments or checkpoint, 2 other error, 3 readers did not report the
// whole stream, 4 interrupted.
#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>

#include "actors/policies.hpp"
#include "bus/cli.hpp"
#include "collect/collector_stage.hpp"
#include "runtime/announce.hpp"
#include "runtime/build_stamp.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Roll a policy in a task; write the transitions as a D4RL-format HDF5 file and/or publish them on the bus.\n"
      "Policies: 'random' (uniform actions) or 'actor:<file>' (the actor of a TD3+BC checkpoint from common/nn)."};
  app.set_version_flag("--version", hipode::runtime::version_text("hipode-collect"));
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  collect::CollectorStageConfig c;
  bool no_infos = false, json = false;
  std::vector<std::string> segment_specs;
  app.add_option("--task", c.task_name, "hopper, halfcheetah or walker2d")
      ->check(CLI::IsMember({"hopper", "halfcheetah", "walker2d"}))
      ->capture_default_str();
  app.add_option("--steps", c.steps, "transitions to collect (the last episode is cut off there)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 40))
      ->capture_default_str();
  app.add_option("--seed", c.seed, "seed of the episode resets and of the random policy")->capture_default_str();
  auto* policy_option =
      app.add_option("--policy", c.policy, "random, or actor:<file> (TD3+BC checkpoint or behaviour actor file)")
          ->capture_default_str();
  auto* steps_option = app.get_option("--steps");
  auto* noise_option =
      app.add_option("--noise", c.noise, "std of Gaussian noise added to each action (clipped to the control range)")
          ->check(CLI::Range(0.0, 100.0))
          ->capture_default_str();
  auto* sample_option =
      app.add_flag("--sample", c.sample, "sample the actor file's tanh-Gaussian policy instead of its deterministic action");
  app.add_option("--segment", segment_specs,
                 "repeatable: policy=<p>,steps=<n>[,noise=<std>][,sample=1][,name=<label>]; segments run one after "
                 "the other, episodes never span two (instead of --policy/--steps/--noise/--sample)")
      ->take_all()
      ->excludes(policy_option)
      ->excludes(steps_option)
      ->excludes(noise_option)
      ->excludes(sample_option);
  app.add_option("--actor-hidden", c.actor_hidden, "hidden layer sizes of the checkpoint's actor")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--max-action", c.max_action, "the checkpoint actor's action bound")->capture_default_str();
  app.add_option("--out,-o", c.out, "HDF5 file to write (overwritten)");
  app.add_option("--publish", c.publish, "also publish the transitions on this stream (e.g. real)");
  app.add_option("--name", c.name, "writer name on the bus (default: collect/<task>)");
  app.add_flag("--no-infos", no_infos, "do not store infos/qpos and infos/qvel");
  app.add_option("--batch", c.batch, "transitions per batch when publishing")->check(CLI::Range(1u, 1u << 20))
      ->capture_default_str();
  bus::add_wait_for_readers_options(app, c.wait_readers, c.wait_readers_s);
  bus::add_expect_readers_options(app, c.expect_readers, c.linger_s);
  bus::add_rate_option(app, c.rate);
  app.add_flag("--json", json, "print a JSON summary on stdout");
  CLI11_PARSE(app, argc, argv);
  bus_options.apply_logging();
  c.infos = !no_infos;
  try {
    for (const std::string& spec : segment_specs) c.segments.push_back(collect::parse_segment(spec));
  } catch (const actors::PolicyError& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  c.from_segment_specs = !segment_specs.empty();
  if (const std::string problem = c.resolve(); !problem.empty()) {
    spdlog::error("{}", problem);
    return 1;
  }
  std::unique_ptr<bus::Participant> participant;
  std::unique_ptr<collect::CollectorStage> stage;
  try {
    if (c.needs_bus()) participant = bus::make_participant(bus_options.config(c.name));
    stage = std::make_unique<collect::CollectorStage>(c, participant.get());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  runtime::stop_on_signals();
  const collect::CollectorStageResult result = stage->run(
      runtime::stop_requested(), [&](uint64_t transitions) { runtime::announce(json, "publishing", transitions); });
  if (json && !result.summary.is_null()) std::cout << result.summary.dump() << std::endl;
  return result.exit_code;
}
