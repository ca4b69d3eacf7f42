// hipode-launch: runs a pipeline description (deploy/pipelines/*.yaml; schema in
// deploy/README.md) with launch::PipelineRunner (pipeline_runner.hpp): every stage its own process
// with `--dds <vendor> --domain <domain>` before its args, a progress table of the whole pipeline
// on stderr (redrawn in place on a terminal, --progress), a summary of every stage's results at
// the end (<run_dir>/summary.json, summary.md).
// With hosts (deploy/README.md), one launcher per host (--host NAME) starts that host's stages and
// follows the others' on the bus; every launcher ends when the whole pipeline has ended, with the
// same exit code.
// Exit code: 0 every required stage exited 0; 1 a required stage failed (or could not start
// because a stage it waits for failed, or the dataset could not be made); 2 bad description or
// arguments; 3 --timeout; 4 interrupted (SIGINT/SIGTERM).
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "pipeline.hpp"
#include "pipeline_runner.hpp"

using namespace hipode;
namespace fs = std::filesystem;

namespace {

launch::StopRequest g_stop;
extern "C" void on_signal(int sig) { g_stop.request(sig); }

std::string self_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Run a hipode pipeline: every stage of the description (deploy/pipelines/*.yaml) as its own process, a progress "
      "table of the whole pipeline from the bus, a summary of every stage's results at the end."};
  std::string pipeline_path, run_dir, bin_dir = self_dir(), status_vendor, host;
  std::vector<std::string> overrides;
  std::string progress = "auto", dashboard = "off";
  double dashboard_linger_s = 0;
  bool dry_run = false, no_bus = false, quiet = false;
  double timeout_s = -1, grace_s = -1, progress_s = -1;
  app.add_option("pipeline", pipeline_path, "the pipeline description (YAML)")->required()->check(CLI::ExistingFile);
  app.add_option("--run-dir", run_dir, "the run folder (default: <run_root>/<name>-<UTC time>)");
  app.add_option("--set", overrides,
                 "override a value of the description: name=, domain=, dataset.path=, <var>=, stages.<stage>.<field>= "
                 "(repeatable)")
      ->take_all();
  app.add_flag("--dry-run", dry_run, "print the resolved commands and exit");
  app.add_option("--timeout", timeout_s, "stop everything after this many seconds (0: never; default: the description's)");
  app.add_option("--grace", grace_s, "seconds between SIGTERM and SIGKILL when stopping (default: the description's)");
  app.add_option("--progress-every", progress_s,
                 "seconds between progress tables on stderr (0: none; redrawn in place: every second at least)");
  app.add_option("--dashboard", dashboard,
                 "start hipode-dashboard beside the pipeline on this port (0: any free one) and print its URL; "
                 "off: none (the last one given counts)")
      ->check(CLI::Range(0, 65535) | CLI::IsMember({"off"}))
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
      ->capture_default_str();
  app.add_option("--dashboard-linger", dashboard_linger_s,
                 "seconds the dashboard keeps serving after the pipeline ended (Ctrl-C ends it sooner)")
      ->capture_default_str();
  app.add_option("--progress", progress,
                 "tty: redraw one progress table in place (ANSI escapes) with a bar per stage, messages above it; "
                 "lines: append a table every --progress-every seconds; auto: tty if stderr is a terminal, else lines")
      ->check(CLI::IsMember({"auto", "tty", "lines"}))
      ->capture_default_str();
  app.add_option("--bin-dir", bin_dir, "where the stages' executables are")->capture_default_str();
  app.add_option("--dds", status_vendor, "vendor of the launcher's own participant (default: the description's status_vendor)")
      ->check(CLI::IsMember({"fastdds", "cyclone"}));
  app.add_flag("--no-bus", no_bus, "do not join the bus (progress from process states only; not with --host)");
  app.add_option("--host", host,
                 "this machine's name in the description's hosts: start its stages only, follow the others' on the "
                 "bus, end when the whole pipeline has ended (run one launcher per host)");
  app.add_flag("--quiet,-q", quiet, "no progress tables");
  CLI11_PARSE(app, argc, argv);

  launch::Pipeline p;
  try {
    p = launch::load_pipeline(pipeline_path, overrides, run_dir, bin_dir);
  } catch (const launch::PipelineError& e) {
    std::cerr << "hipode-launch: " << e.what() << std::endl;
    return 2;
  }
  if (timeout_s >= 0) p.timeout_s = timeout_s;
  if (grace_s >= 0) p.grace_s = grace_s;
  if (progress_s >= 0) p.progress_every_s = progress_s;
  if (quiet) p.progress_every_s = 0;
  if (!status_vendor.empty()) p.status_vendor = status_vendor;
  std::optional<launch::PipelineRunner> runner;
  try {
    runner.emplace(std::move(p), launch::RunnerConfig{.description = pipeline_path,
                                                      .bin_dir = bin_dir,
                                                      .host = host,
                                                      .no_bus = no_bus,
                                                      .dry_run = dry_run,
                                                      .progress_in_place = progress == "tty" ||
                                                                           (progress == "auto" && ::isatty(STDERR_FILENO)),
                                                      .dashboard_port = dashboard == "off" ? -1 : std::stoi(dashboard),
                                                      .dashboard_linger_s = dashboard_linger_s});
  } catch (const launch::PipelineError& e) {
    std::cerr << "hipode-launch: " << e.what() << std::endl;
    return 2;
  }
  if (dry_run) {
    runner->print_commands(std::cout);
    return 0;
  }
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  return runner->run(g_stop).exit_code;
}
