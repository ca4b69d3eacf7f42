// Child processes for whole-process tests: start an executable with its
// output in files, wait with a deadline, kill. Every child is killed when its
// Process is destroyed, so a failing test leaves nothing running.
#pragma once

#include <chrono>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

namespace hipode::testing {

class Process {
 public:
  // Starts `program` (a path) with `args`; stdout and stderr go to files in
  // `log_dir` named after `label`.
  Process(const std::string& program, const std::vector<std::string>& args, const std::string& log_dir,
          const std::string& label);
  ~Process();
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  // Exit code (128 + signal if killed by one), or nullopt if still running at the deadline.
  std::optional<int> wait(std::chrono::milliseconds timeout);
  void kill(int signal);
  bool running();
  // Waits until stdout has a line starting with `prefix`; returns it.
  std::optional<std::string> wait_for_line(const std::string& prefix, std::chrono::milliseconds timeout);

  std::string stdout_text() const;
  std::string stderr_text() const;
  std::string last_stdout_line() const;
  const std::string& label() const { return label_; }

 private:
  int pid_ = -1;
  std::optional<int> status_;
  std::string label_, out_path_, err_path_;
};

// Prints the processes' stdout and stderr when the current test has failed,
// so a failure in CI says what the processes said. Declare after them.
class DumpOnFailure {
 public:
  DumpOnFailure(std::initializer_list<const Process*> processes) : processes_(processes) {}
  ~DumpOnFailure();

 private:
  std::vector<const Process*> processes_;
};

// A fresh folder under the build tree for one test's logs.
std::string make_log_dir(const std::string& test_name);

}  // namespace hipode::testing
