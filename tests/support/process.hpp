// Child processes for whole-process tests: start an executable with its
// output in files, wait with a deadline, kill. Every child is killed when its
// Process is destroyed, and stopped when the test binary dies, so a failing or
// crashing test leaves nothing running.
// The mechanics are common/runtime's ChildProcess (also used by hipode-launch).
#pragma once

#include <chrono>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include "runtime/child_process.hpp"

namespace hipode::testing {

// HIPODE_TEST_TIME_SCALE (a whole number, default 1; deploy/test.sh --sanitize sets it): how much
// longer than written a whole-process test waits for its processes.
int time_scale();

class Process : public runtime::ChildProcess {
 public:
  // Starts `program` (a path) with `args`; stdout and stderr go to files in
  // `log_dir` named after `label`; `environment` entries ("NAME=value") override the parent's.
  Process(const std::string& program, const std::vector<std::string>& args, const std::string& log_dir,
          const std::string& label, const std::vector<std::string>& environment = {})
      : ChildProcess(program, args, log_dir + "/" + label + ".out", log_dir + "/" + label + ".err", label,
                     options_with(environment)) {}
  // The deadlines a test gives, times time_scale(): sanitized builds run 2-5 times slower.
  std::optional<int> wait(std::chrono::milliseconds timeout) { return ChildProcess::wait(timeout * time_scale()); }
  std::optional<int> poll() { return ChildProcess::wait(std::chrono::milliseconds(0)); }
  // Start-up waits ("ready") are hang detectors, not speed checks: the tests give 60 s (a learner
  // took 16 s to say "ready" at load 15 on 2 cores, and 20 s once did not suffice).
  std::optional<std::string> wait_for_line(const std::string& prefix, std::chrono::milliseconds timeout) {
    return ChildProcess::wait_for_line(prefix, timeout * time_scale());
  }

 private:
  static runtime::ChildOptions options_with(const std::vector<std::string>& environment) {
    runtime::ChildOptions o = runtime::ChildOptions::stopping_with_parent();
    o.environment = environment;
    return o;
  }
};

// Prints the processes' stdout and stderr when the current test has failed,
// so a failure in CI says what the processes said. Declare after them.
class DumpOnFailure {
 public:
  DumpOnFailure(std::initializer_list<const runtime::ChildProcess*> processes) : processes_(processes) {}
  ~DumpOnFailure();

 private:
  std::vector<const runtime::ChildProcess*> processes_;
};

// Whether `pid` is a process that still runs: an orphan reaped by init, or left a zombie where
// nothing reaps, is not running (kill(pid, 0) would say it is).
bool process_running(int pid);

// A fresh folder for one test's logs, never one an earlier attempt wrote: <root>/<name>, or
// <root>/<name>.attempt2, .attempt3, ... if that exists (ctest --repeat, or a second ctest on the
// same root), so a failure's logs outlive the reruns. <root> is HIPODE_TEST_LOG_DIR if set (the
// run folder deploy/test.sh and deploy/stress-suite.sh give each run), else build/test-logs.
// With HIPODE_TEST_KEEP_LOGS=failed, the folders a test made under its own name are removed
// when it passes (shared inputs such as LearnSources-<pid> stay). Prints the path ("logs: ...").
std::string make_log_dir(const std::string& test_name);
// The root above.
std::string log_root();

}  // namespace hipode::testing
