// hipode-train-behaviour: trains a behaviour policy online with SAC in Hopper, HalfCheetah or
// Walker2d, as D4RL made its datasets' policies; the run (its folder's layout included) is
// behaviour::BehaviourRun's (producers/behaviour/behaviour_run.hpp), this parses the command line.
// Exit code: 0 done, 1 bad arguments or checkpoint, 2 other error, 4 interrupted (checkpointed).
#include <CLI/CLI.hpp>

#include <iostream>

#include "behaviour/behaviour_run.hpp"
#include "nn/checkpoint.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Train a behaviour policy online with SAC (automatic entropy tuning) in a MuJoCo task, evaluate it\n"
      "along the way and checkpoint everything; started again with the same --out it resumes exactly."};
  behaviour::BehaviourConfig c;
  std::string out;
  app.add_option("--task", c.task, "hopper, halfcheetah or walker2d")
      ->check(CLI::IsMember({"hopper", "halfcheetah", "walker2d"}))
      ->capture_default_str();
  app.add_option("--out,-o", out, "run folder (created; resumed from if it holds a checkpoint)")->required();
  app.add_option("--steps", c.steps, "train until this many environment steps in total")
      ->check(CLI::Range(std::int64_t(1), std::int64_t(1) << 40))
      ->capture_default_str();
  app.add_option("--seed", c.seed, "seed of network init, exploration, batches and episode resets")->capture_default_str();
  app.add_option("--eval-every", c.eval_every, "evaluate (and save the actor) every N environment steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--eval-episodes", c.eval_episodes, "deterministic episodes per evaluation")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--checkpoint-every", c.checkpoint_every, "write the full checkpoint every N environment steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--start-steps", c.online.start_steps, "uniform random actions for the first N steps")
      ->capture_default_str();
  app.add_option("--update-after", c.online.update_after, "first gradient step after N environment steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--batch", c.online.batch_size, "batch size")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--replay", c.online.replay_capacity, "replay capacity (transitions)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--hidden", c.online.sac.actor_hidden, "hidden layer sizes of actor and critics")
      ->delimiter(',')
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  c.out = out;
  try {
    behaviour::BehaviourRun run(c);
    runtime::stop_on_signals();
    return run.run(runtime::stop_requested()) ? 0 : 4;
  } catch (const behaviour::BehaviourRunError& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  } catch (const nn::CheckpointError& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 2;
  }
}
