// hipode-experiment: plans, runs, watches and reports an experiment description
// (deploy/experiments/*.yaml): datasets x synthetic-data conditions x learners x seeds.
#include <signal.h>
#include <unistd.h>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>

#include "experiment.hpp"
#include "report.hpp"
#include "runner.hpp"
#include "runtime/build_stamp.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;
namespace fs = std::filesystem;

namespace {


void print_status(const experiment::Experiment& e, const experiment::Status& s, bool all_lines) {
  const std::size_t total = s.done + s.running + s.left;
  std::cout << "experiment " << e.name << ": " << s.done << " done, " << s.running << " running, " << s.left
            << " left of " << total << "; runner "
            << (s.runner_pid ? fmt::format("pid {}{}", s.runner_pid, s.paused ? " (paused)" : "") : "not running")
            << fmt::format("; about {:.1f} h to go at {} {} at a time{}\n", s.eta_seconds / 3600, s.eta_jobs,
                           s.eta_jobs == 1 ? "job" : "jobs",
                           s.eta_guessed ? " (partly guessed from the budget: some kinds of job have not finished once)" : "");
  if (isatty(STDOUT_FILENO) && total > 0) {
    const int width = 50, filled = int(width * double(s.done) / double(total));
    std::cout << "[" << std::string(std::size_t(filled), '#') << std::string(std::size_t(width - filled), '.') << "] "
              << fmt::format("{:.0f}%", 100.0 * double(s.done) / double(total)) << "\n";
  }
  // Each dataset's block answers once it is whole; the first unfinished one is being worked on.
  std::cout << "  blocks:";
  for (const auto& b : s.blocks)
    std::cout << fmt::format(" {} {}/{}{}", b.name, b.done, b.total,
                             b.done < b.total ? fmt::format(" (~{:.1f} h)", b.eta_seconds / 3600) : "");
  std::cout << "\n";
  for (const auto& l : s.lines)
    if (all_lines || l.state == "running")
      std::cout << fmt::format("  {:8} {:52} {}\n", l.state, l.id, l.detail);
}

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Plan, run, watch and report an experiment (deploy/experiments/*.yaml, schema in experiments/README.md):\n"
      "datasets x conditions (real only, + synthetic data of an augmenter) x learners x seeds. Synthetic data is\n"
      "made once per dataset, condition and augmenter seed and reused by every learner and seed. Finished runs\n"
      "leave small JSON records under results/<name>/ (commit them); bulky files go to work/<name>/.\n"
      "Exit code: 0 done, 1 some job failed (its log is named), 2 a bad description or option, 3 `run` stopped\n"
      "before the end (by `stop` or a signal; `run` again resumes), so `run a && run b` ends there."};
  app.set_version_flag("--version", hipode::runtime::version_text("hipode-experiment"));
  app.require_subcommand(1);
  std::string description;
  std::vector<std::string> overrides;
  std::string bin_dir;
  auto add_common = [&](CLI::App* sub) {
    sub->add_option("description", description, "the experiment description (YAML)")->required()->check(CLI::ExistingFile);
    sub->add_option("--set", overrides, "override: name=..., seeds=[0,1], datasets=[...], budget.<key>=value");
    sub->add_option("--bin-dir", bin_dir, "where the hipode executables are (default: this one's folder)");
  };
  auto* plan_cmd = app.add_subcommand("plan", "print every job with its command, and what is done");
  add_common(plan_cmd);
  bool plan_commands = false;
  plan_cmd->add_flag("--commands", plan_commands, "print each job's commands");
  auto* run_cmd = app.add_subcommand("run", "run what is left (resumes stopped runs; never redoes a finished one)");
  add_common(run_cmd);
  experiment::RunOptions run_options;
  run_cmd->add_option("--jobs,-j", run_options.jobs, "jobs at a time")->check(CLI::Range(1, 64))->capture_default_str();
  run_cmd->add_option("--nice", run_options.nice, "niceness of the runner and its jobs")->check(CLI::Range(0, 19))->capture_default_str();
  run_cmd->add_option("--only", run_options.only, "job id prefixes to run, e.g. learn/hopper-random (and what they need)");
  run_cmd->add_flag("--skip-more-seeds", run_options.skip_more_seeds,
                    "leave more_seeds' jobs (the second look) for a later run, e.g. to run another experiment first");
  run_cmd->add_option("--progress-every", run_options.progress_seconds, "seconds between progress lines")->capture_default_str();
  auto* status_cmd = app.add_subcommand("status", "done / running / left, ETA from the measured rates");
  add_common(status_cmd);
  bool status_all = false;
  status_cmd->add_flag("--all", status_all, "a line for every job, not only the running ones");
  auto* report_cmd = app.add_subcommand("report", "tables, statistics and plots from the committed records alone");
  add_common(report_cmd);
  experiment::ReportOptions report_options;
  report_cmd->add_option("--out", report_options.out_dir, "where report.md and the PNGs go (default: results/<name>)");
  report_cmd->add_option("--resamples", report_options.resamples, "bootstrap resamples")->capture_default_str();
  auto* pause_cmd = app.add_subcommand("pause", "SIGSTOP the running runner and its jobs (e.g. to time something)");
  add_common(pause_cmd);
  auto* resume_cmd = app.add_subcommand("resume", "SIGCONT what pause stopped");
  add_common(resume_cmd);
  auto* stop_cmd = app.add_subcommand("stop", "stop the runner: its jobs checkpoint; `run` again resumes them");
  add_common(stop_cmd);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  // Progress and errors on stderr (status and plan print on stdout).
  spdlog::set_default_logger(spdlog::stderr_color_mt("hipode-experiment"));
  spdlog::set_pattern("[%Y-%m-%d %H:%M:%S] [%^%l%$] %v");
  if (bin_dir.empty()) bin_dir = fs::canonical("/proc/self/exe").parent_path().string();

  try {
    const experiment::Experiment e = experiment::load_experiment(description, overrides);
    const std::vector<experiment::Job> jobs = experiment::plan(e, bin_dir);
    if (*plan_cmd) {
      for (const auto& j : jobs) {
        std::cout << (fs::exists(j.record) ? "done  " : "      ") << j.id << "\n";
        if (plan_commands)
          for (const auto& c : j.commands) {
            std::cout << "       ";
            for (const auto& a : c.argv) std::cout << " " << a;
            std::cout << "\n";
          }
      }
      std::cout << jobs.size() << " jobs; records in " << e.results_dir.string() << ", work files in "
                << e.work_dir.string() << "\n";
      return 0;
    }
    if (*run_cmd) {
      runtime::stop_on_signals();
      run_options.stop = &runtime::stop_requested();
      run_options.binaries_from = bin_dir;
      const int failed = experiment::run_plan(e, jobs, run_options);
      if (failed > 0) return 1;
      return runtime::stop_requested() ? 3 : 0;
    }
    if (*status_cmd) {
      print_status(e, experiment::experiment_status(e, jobs), status_all);
      return 0;
    }
    if (*report_cmd) {
      if (report_options.out_dir.empty()) report_options.out_dir = e.results_dir;
      const fs::path report = experiment::write_report(e, jobs, report_options);
      std::cout << "report: " << report.string() << "\n";
      return 0;
    }
    const int signal = *pause_cmd ? SIGSTOP : *resume_cmd ? SIGCONT : SIGTERM;
    experiment::signal_runner(e, signal);
    std::cout << (signal == SIGSTOP ? "paused " : signal == SIGCONT ? "resumed " : "stopping ") << e.name << "\n";
    return 0;
  } catch (const experiment::ExperimentError& ex) {
    spdlog::error("{}", ex.what());
    return 2;
  } catch (const std::exception& ex) {
    spdlog::error("{}", ex.what());
    return 1;
  }
}
