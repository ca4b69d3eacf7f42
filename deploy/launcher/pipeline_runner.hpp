// The launcher's pipeline runner: every stage of a pipeline description (pipeline.hpp) its own
// process (own process group) with stdout/stderr in <run_dir>/logs/<stage>.{out,err}, started once
// the stages it waits for are ready or done, restarted by its policy, and followed on the bus
// (hipode/status, hipode/learner_report; with hosts, the other hosts' launchers on
// hipode/launch/*) for a progress table on stderr (appended, or redrawn in place: live_table.hpp).
// It stops everything (SIGTERM, SIGKILL after the
// grace period) when asked to, when a required stage fails and at the timeout, and ends with a
// summary of every stage's result: the JSON object each printed as its last stdout line, in
// <run_dir>/summary.json and summary.md, and as a table on stdout.
// hipode-launch (launch_main.cpp) parses its command line into a RunnerConfig and runs this;
// tests run it in their own process (tests/pipeline/pipeline_runner_test.cpp).
#pragma once

#include <nlohmann/json.hpp>

#include <atomic>
#include <iosfwd>
#include <string>

#include "pipeline.hpp"

namespace hipode::launch {

// A request to stop the run, as a signal handler makes it (both fields are lock-free atomics):
// the first signal's number, and how many came (a second one skips the grace period).
struct StopRequest {
  std::atomic<int> signal{0};
  std::atomic<int> count{0};
  void request(int sig) {
    signal = sig;
    count.fetch_add(1);
  }
};

struct RunnerConfig {
  std::string description;  // the description's path: copied into the run folder, named in messages
  std::string bin_dir;      // where the stages' executables are
  std::string host;         // this machine among the description's hosts; "" without hosts
  bool no_bus = false;      // progress from process states only (not with hosts)
  bool dry_run = false;     // only print_commands: hosts may then be printed without a host
  // Redraw one progress table in place (ANSI escapes; for a terminal) with a bar per stage, the
  // launcher's messages above it, instead of appending a table every progress_every seconds.
  bool progress_in_place = false;
  // >= 0: start hipode-dashboard beside the pipeline on its bus, serving this port (0: any free
  // one); its URL is printed at the start and kept in summary.json. It is no stage: if it cannot
  // start, the pipeline runs without it.
  int dashboard_port = -1;
  double dashboard_linger_s = 0;  // keep it serving this long after the pipeline's end
};

// How a run ended. exit_code: 0 every required stage exited 0; 1 a required stage failed (or could
// not start because a stage it waits for failed, or the dataset or identities could not be made);
// 2 the set-up is unusable (a stage's executable is missing, no run folder); 3 timeout; 4 stopped.
struct RunReport {
  int exit_code = 0;
  std::string result = "ok";  // ok | failed | timeout | interrupted | refused
  std::string message;
  std::string failed_stage;
  nlohmann::json summary;     // what summary.json holds; null if no stage was started
};

class PipelineRunner {
 public:
  // Throws PipelineError, naming the description, when it and the config do not go together:
  // hosts without --host, a host it does not have, no bus with hosts, a discovery server with a
  // launcher that is not Fast DDS, security that cannot work (Pipeline::security_problem).
  PipelineRunner(Pipeline pipeline, RunnerConfig config);

  // The resolved commands of this host's stages (every host's without one), as --dry-run prints them.
  void print_commands(std::ostream& out) const;

  // Runs the pipeline to its end. Progress and reasons go to stderr, the summary table to stdout.
  RunReport run(const StopRequest& stop);

  const Pipeline& pipeline() const { return pipeline_; }

 private:
  Pipeline pipeline_;
  RunnerConfig config_;
  bool dataset_here_ = true;  // with hosts, the dataset is made only by the producer's host
};

}  // namespace hipode::launch
