// Child processes: start an executable with stdout/stderr in files, wait with a deadline,
// signal, kill. A ChildProcess still running when destroyed is killed (SIGKILL) and reaped,
// so an owner that fails leaves nothing running. Used by hipode-launch (deploy/launcher)
// and the whole-process tests (tests/support/process.hpp).
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace hipode::runtime {

struct ChildOptions {
  // Put the child in its own process group, so a Ctrl-C at the terminal reaches only the
  // parent, which then stops its children in order (hipode-launch).
  bool own_process_group = false;
  // Extra environment entries "NAME=value" (override the parent's).
  std::vector<std::string> environment;
  // The child (a hipode executable: runtime::prepare_process) gets SIGTERM when this process dies.
  bool stop_with_parent = false;

  static ChildOptions stopping_with_parent() {
    ChildOptions o;
    o.stop_with_parent = true;
    return o;
  }
};

class ChildProcess {
 public:
  // Starts `program` (a path) with `args`; stdout to `out_path`, stderr to `err_path`
  // (truncated), stdin from /dev/null. Throws std::runtime_error if it cannot start.
  ChildProcess(const std::string& program, const std::vector<std::string>& args, const std::string& out_path,
               const std::string& err_path, const std::string& label, const ChildOptions& options = {});
  virtual ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Exit code (128 + signal if killed by one), or nullopt if still running at the deadline.
  std::optional<int> wait(std::chrono::milliseconds timeout);
  // The exit code if it has ended (reaps it), without waiting.
  std::optional<int> poll() { return wait(std::chrono::milliseconds(0)); }
  // CPU seconds (user + system) of the ended child and of the descendants it waited for; nullopt
  // while it runs. Unlike wall time, it does not grow while the child waits for a busy CPU or is
  // stopped (SIGSTOP).
  std::optional<double> cpu_seconds() const { return cpu_seconds_; }
  void kill(int signal);
  bool running();
  // Waits until stdout has a line starting with `prefix`, or the JSON form of that event
  // ({"event":"<prefix>...", runtime/announce.hpp); returns it.
  std::optional<std::string> wait_for_line(const std::string& prefix, std::chrono::milliseconds timeout);
  // Whether stdout has such a line now.
  bool has_line(const std::string& prefix) const;
  static bool line_starts(const std::string& line, const std::string& prefix);

  std::string stdout_text() const;
  std::string stderr_text() const;
  std::string last_stdout_line() const;
  // The last `lines` lines of stderr.
  std::string stderr_tail(size_t lines) const;
  const std::string& label() const { return label_; }
  pid_t pid() const { return pid_; }
  const std::string& out_path() const { return out_path_; }
  const std::string& err_path() const { return err_path_; }

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::optional<double> cpu_seconds_;
  std::string label_, out_path_, err_path_;
};

// "exit code 3", "killed by SIGKILL" for a code of ChildProcess::wait.
std::string describe_exit(int code);

}  // namespace hipode::runtime
