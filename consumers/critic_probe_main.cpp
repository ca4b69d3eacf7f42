// hipode-critic-probe: how a finished (or stopped) TD3+BC run's critic values the rows of datasets
// (learn/critic_probe.hpp does the work).
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <iostream>

#include "learn/critic_probe.hpp"
#include "runtime/build_stamp.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "How a hipode-learn TD3+BC run's critic values rows of D4RL files: the mean Q1(s, a) with each row's\n"
      "action and Q1(s, pi(s)) with the run's actor, over evenly spaced rows. By default on the run's own\n"
      "real and synthetic files, so the critics of two conditions can be compared on the same real rows\n"
      "(deploy/experiments/critic-values.py --probe). Exit 0, or 2 naming what is wrong."};
  app.set_version_flag("--version", runtime::version_text("hipode-critic-probe"));
  std::string run_dir;
  learn::CriticProbeOptions options;
  bool json = false;
  app.add_option("--run", run_dir, "a hipode-learn run folder of algorithm td3bc (config.json, checkpoint.ckpt)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--file", options.files, "D4RL files to probe (default: the run's real_file and synthetic_files)");
  app.add_option("--max-rows", options.max_rows, "rows per file, evenly spaced")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--true-states", options.true_states,
                 "also roll this many evenly spaced states of the first file out in the task under the run's actor: "
                 "the discounted true return beside Q1(s, pi(s)), which estimates it")
      ->capture_default_str();
  app.add_option("--horizon", options.horizon, "steps of each of those rollouts")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "print the report as one JSON object, the only thing on stdout");
  CLI11_PARSE(app, argc, argv);
  try {
    const learn::CriticProbeReport report = learn::probe_critic(run_dir, options);
    if (json) {
      nlohmann::json j = report.to_json();
      j["command"] = std::vector<std::string>(argv, argv + argc);
      std::cout << j.dump() << std::endl;
      return 0;
    }
    std::cout << fmt::format("{} ({} on {}, step {} of {})\n", report.run_dir, report.algo, report.task, report.step,
                             report.steps);
    for (const auto& f : report.files)
      std::cout << fmt::format("  {}: {} rows, mean Q1(s, a) {:.3f}, mean Q1(s, pi(s)) {:.3f}\n", f.file, f.rows,
                               f.q_data_action, f.q_policy_action);
    if (report.truth) {
      const learn::CriticTruth& t = *report.truth;
      std::cout << fmt::format("  from {} states of {} ({} unstable), {} steps, discount {:.4g}: mean Q1(s, pi(s)) {:.3f}, "
                               "true return {:.3f} (error {:+.3f} +- {:.3f}), with the target smoothing noise {:.3f} "
                               "(error {:+.3f} +- {:.3f})\n",
                               t.states, t.file, t.unstable, t.horizon, t.discount, t.q_policy_action, t.true_return,
                               t.error, t.error_standard_error, t.smoothed_return, t.smoothed_error,
                               t.smoothed_error_standard_error);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "hipode-critic-probe: " << e.what() << std::endl;
    return 2;
  }
}
