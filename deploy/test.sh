#!/usr/bin/env bash
# Runs hipode's test suite: installs what is missing, builds, runs ctest.
#   ./deploy/test.sh [ctest args]              the suite on the normal build (build/)
#   ./deploy/test.sh --sanitize [ctest args]   the suite under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/)
#   ./deploy/test.sh --tsan [ctest args]       the bus tests under ThreadSanitizer (build-tsan/; default -L bus)
# Extra arguments go to ctest, e.g.  ./deploy/test.sh -R Interop   or   -L bus
# Logs of each run: <build>/test-logs/<UTC time>/ (printed at the end).
# Suppressions, each with its reason: deploy/sanitizers/.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=""
case "${1:-}" in
  --sanitize|--tsan) mode="$1"; shift ;;
esac
./deploy/install-deps.sh
# Every run keeps its own folder, <build>/test-logs/<UTC time>/: ctest.log (ctest's whole output)
# and the logs of every test that failed (tests/support/process.hpp: HIPODE_TEST_LOG_DIR; a
# passing test's logs are removed unless HIPODE_TEST_KEEP_LOGS=all). Nothing is overwritten by
# a later run. The suite under load, N rounds and a tally: deploy/stress-suite.sh.
run_suite() {
  local dir=$1 timeout=$2
  shift 2
  local logs
  logs="$PWD/$dir/test-logs/$(date -u +%Y%m%dT%H%M%SZ)"
  mkdir -p "$logs"
  export HIPODE_TEST_LOG_DIR="$logs" HIPODE_TEST_KEEP_LOGS="${HIPODE_TEST_KEEP_LOGS:-failed}"
  # As root, in a network namespace of its own: two suites at once on one machine (two checkouts)
  # use the same DDS domain ids and would read each other's streams (docs/results.md, "Flakes
  # seen"). HIPODE_TEST_NETNS=0 runs on the host's loopback.
  local run=()
  if [[ "${HIPODE_TEST_NETNS:-1}" != 0 && $(id -u) -eq 0 ]] && command -v ip >/dev/null; then
    test_ns="hipode-test-$$"
    trap 'ip netns del "$test_ns" 2>/dev/null || true' EXIT
    ip netns add "$test_ns"
    ip netns exec "$test_ns" ip link set lo up
    # Ephemeral ports below every DDS domain's (7400 + 250 d): the tests use domains whose ports lie
    # in the kernel's default ephemeral range, where a socket of one test hears another's domain
    # (docs/bus.md, "Domains and ephemeral ports").
    ip netns exec "$test_ns" sysctl -q -w net.ipv4.ip_local_port_range="1024 7399"
    run=(ip netns exec "$test_ns")
  fi
  local rc=0
  "${run[@]}" ctest --test-dir "$dir" --output-on-failure -j2 --timeout "$timeout" --output-log "$logs/ctest.log" "$@" || rc=$?
  echo "test logs of this run (failed tests only unless HIPODE_TEST_KEEP_LOGS=all): $logs"
  # Fast DDS shared-memory segments had piled up in /dev/shm (148 files, 39 MB after some sessions):
  # `fastdds discovery` on its builtin transports left 5 a run. It now runs on UDP (the profile
  # hipode_discovery_server, deploy/qos/fastdds.xml), and Hosts.NetworkProfiles fails if it leaves
  # any. hipode's own participants are UDP only. Fast DDS's tool removes any still left by another
  # source that no live process holds, and says how many.
  if command -v fastdds >/dev/null; then
    timeout 60 fastdds shm clean 2>&1 | sed 's/^/fastdds shm clean: /' || true
  fi
  return $rc
}

# Two at a time: each process test uses its own DDS domain. Each test runs once: a test that
# fails on a loaded machine has a cause to find (docs/results.md, "Flakes seen"), not a rerun.
if [[ -z "$mode" ]]; then
  mkdir -p build
  ./deploy/build.sh
  run_suite build 600 "$@"
  exit
fi

supp="$PWD/deploy/sanitizers"
if [[ "$mode" == "--sanitize" ]]; then
  dir=build-asan
  sanitizers="address,undefined"
  targets=()
  # new_delete_type_mismatch=0: Fast DDS 2.9 deletes its StatisticsReaderImpl (64 bytes) through
  # RTPSReader's destructor (56) whenever a participant goes; ASan has no per-library switch for it.
  export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:detect_stack_use_after_return=0:new_delete_type_mismatch=0"
  export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$supp/ubsan.supp"
  export HIPODE_TEST_TIME_SCALE=3   # tests/support/process.hpp: whole-process tests wait 3 times longer (ctest 4 times: tests/CMakeLists.txt)
  args=("$@")
else
  dir=build-tsan
  sanitizers="thread"
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp"
  args=("$@")
  export HIPODE_TEST_TIME_SCALE=3
  targets=()
  if [[ ${#args[@]} -eq 0 ]]; then  # the bus tests and the executables they start: all they need built
    args=(-L bus)
    targets=(--target hipode_bus_test hipode_stream_process_test hipode-send-pattern hipode-verify-stream)
  fi
fi
cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Release -DHIPODE_SANITIZE="$sanitizers"
cmake --build "$dir" -j"$(nproc 2>/dev/null || echo 2)" "${targets[@]+"${targets[@]}"}"
# No reruns here either: a sanitizer finding is never a flake. Sanitized code runs 2-5 times slower.
run_suite "$dir" 1200 "${args[@]}"
