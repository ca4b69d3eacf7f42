#include "runtime/process_setup.hpp"

#include <malloc.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <cstring>
#include <string>

namespace hipode::runtime {

namespace {
std::atomic<bool> g_stop_requested{false};
extern "C" void on_stop_signal(int) { g_stop_requested = true; }
}  // namespace

const std::atomic<bool>& stop_requested() { return g_stop_requested; }

void stop_on_signals() {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
}

bool tune_malloc() {
  // 32 MiB is the largest mmap threshold glibc accepts on 64-bit (HEAP_MAX_SIZE / 2).
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024) == 1;
  const bool trim_ok = mallopt(M_TRIM_THRESHOLD, 512 * 1024 * 1024) == 1;
  const bool pad_ok = mallopt(M_TOP_PAD, 64 * 1024 * 1024) == 1;
  return mmap_ok && trim_ok && pad_ok;
}

void prepare_process(int argc, char** argv) {
  (void)argc;
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  const char* no_reexec = std::getenv("HIPODE_NO_REEXEC");
  const bool wanted = !(no_reexec && std::strcmp(no_reexec, "1") == 0);
  if (wanted && !(tunables && std::strstr(tunables, "glibc.malloc.hugetlb"))) {
    std::string value = tunables && *tunables ? std::string(tunables) + ":" : std::string();
    value += "glibc.malloc.hugetlb=1";
    setenv("GLIBC_TUNABLES", value.c_str(), 1);
    execv("/proc/self/exe", argv);  // returns only on failure: carry on without huge pages
  }
  tune_malloc();
  stop_with_parent_if_asked();
}

void stop_with_parent_if_asked() {
  const char* parent = std::getenv(kStopWithParentVariable);
  if (!parent || !*parent) return;
  const pid_t expected = static_cast<pid_t>(std::strtol(parent, nullptr, 10));
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  // The parent may have died before the line above: then nobody would ever send the signal.
  if (getppid() != expected) raise(SIGTERM);
}

}  // namespace hipode::runtime
