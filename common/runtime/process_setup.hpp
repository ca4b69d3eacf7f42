// Start-up of every hipode executable: memory allocation tuned for large,
// reused buffers (transition batches, network weights). Call first in main.
#pragma once

#include <atomic>

namespace hipode::runtime {

// 1. Makes glibc back its heap with transparent huge pages
//    (GLIBC_TUNABLES=glibc.malloc.hugetlb=1). glibc reads tunables only at
//    start-up, so the process re-executes itself once with the variable set;
//    the pid stays the same. HIPODE_NO_REEXEC=1 turns this off (debuggers).
//    Measured on the bus writer: 35x fewer page faults, 1.6x less CPU per batch.
// 2. Raises malloc's mmap and trim thresholds so buffers over 128 KiB are not
//    mmapped and page-faulted again on every use (docs/bus.md, Throughput).
// 3. stop_with_parent_if_asked().
void prepare_process(int argc, char** argv);

// A parent that must not leave its children running when it dies (hipode-launch, the experiment
// runner: ChildOptions::stop_with_parent) puts its pid in this variable; the child then gets
// SIGTERM when the parent dies, even by SIGKILL (prctl PR_SET_PDEATHSIG), and stops as on Ctrl-C.
inline constexpr const char* kStopWithParentVariable = "HIPODE_STOP_WITH_PARENT";
void stop_with_parent_if_asked();

// Only step 2; for tests and libraries that cannot re-execute.
bool tune_malloc();

// The flag SIGINT and SIGTERM set once stop_on_signals() has installed the handler: long work
// polls it and ends cleanly (aborted end records, checkpoints, run folders written).
const std::atomic<bool>& stop_requested();
void stop_on_signals();

}  // namespace hipode::runtime
