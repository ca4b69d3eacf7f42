#!/usr/bin/env bash
# Runs the test suite N times under CPU load and prints a tally: does any test fail when the
# machine is busy? A flake is a bug; this is how one is found and how a fix is shown.
set -euo pipefail

usage() {
  cat <<'EOF'
Usage: deploy/stress-suite.sh [options] [N] [-- ctest args]

Runs ctest N times (default 10) on the build in build/, each test once per round (no reruns),
while `stress-ng --cpu 2` keeps both cores busy for the whole duration. Prints each round's
result and a final tally with the names of the tests that failed and how often.

  N                   rounds (default 10)
  --cpu K             stress-ng CPU workers (default 2; 0: no load)
  -j J                tests run at once (ctest -j, default 2, as deploy/test.sh)
  --no-build          do not run deploy/build.sh first
  --no-netns          do not run the rounds in a network namespace of their own
  --continue DIR      add rounds to the tally in DIR (a build/stress/<time>/ of an earlier run,
                      e.g. one cut short when a session ended) up to N rounds in all; refused if
                      any source file changed since the commit that tally began on (only docs/,
                      results/ and this script may differ)
  -h, --help          this text
  -- ARGS             passed to ctest, e.g.  -- -L bus   or   -- -R 'SilentLoss|KilledWriter'

Everything lands in build/stress/<UTC time>/:
  round-K/ctest.log       ctest's full output of round K (--output-log)
  round-K/output.txt      what ctest printed (with --output-on-failure)
  round-K/test-logs/      the logs of the tests that FAILED in round K (HIPODE_TEST_LOG_DIR;
                          passing tests' logs are removed: HIPODE_TEST_KEEP_LOGS=failed)
  tally.txt               the per-round lines and the tally printed at the end

As root (and with iproute2) the rounds run in a network namespace of their own, so DDS traffic of
other people's runs on this machine (same domain ids) cannot reach these tests; the namespace
and stress-ng are removed on exit, also on Ctrl-C. stress-ng is installed with apt if missing.
tally.txt names the commit the rounds tested, so a tally that spans several runs (--continue)
is still a tally of one piece of code.
Exit code: 0 if every round was clean, 1 otherwise, 2 on a usage or set-up error.

The full tally (on 2 cores a round takes about 13 min quiet and 22 min under load, so nearly 4 hours;
a session cut short is picked up with --continue):  deploy/stress-suite.sh 10
EOF
}

rounds=10 cpu=2 jobs=2 build=1 netns=1 continue_dir=""
ctest_args=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --cpu) cpu=${2:?--cpu needs a number}; shift 2 ;;
    -j) jobs=${2:?-j needs a number}; shift 2 ;;
    --no-build) build=0; shift ;;
    --no-netns) netns=0; shift ;;
    --continue) continue_dir=${2:?--continue needs a directory}; shift 2 ;;
    --) shift; ctest_args=("$@"); break ;;
    ''|*[!0-9]*) echo "stress-suite: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    *) rounds=$1; shift ;;
  esac
done
[[ $rounds -ge 1 ]] || { echo "stress-suite: N must be at least 1" >&2; exit 2; }

cd "$(dirname "$0")/.."
root_dir=$PWD
sudo=""
[[ $(id -u) -eq 0 ]] || sudo="sudo"

if [[ $cpu -gt 0 ]] && ! command -v stress-ng >/dev/null; then
  echo "stress-suite: installing stress-ng (apt)"
  $sudo apt-get install -y stress-ng >/dev/null || { $sudo apt-get update >/dev/null && $sudo apt-get install -y stress-ng >/dev/null; }
fi
if [[ $build -eq 1 ]]; then
  ./deploy/build.sh
fi
[[ -d build ]] || { echo "stress-suite: no build/ (run deploy/build.sh)" >&2; exit 2; }

# The code under test: rounds of one tally must all test the same sources.
commit=$(git rev-parse HEAD 2>/dev/null || echo unknown)
code_changed() {  # $1: a commit; true if a source file differs from it (working tree included)
  ! git diff --quiet "$1" -- . ':(exclude)docs' ':(exclude)results' ':(exclude)deploy/stress-suite.sh'
}
first=1
if [[ -n "$continue_dir" ]]; then
  out=$(cd "$continue_dir" && pwd) || { echo "stress-suite: no directory $continue_dir" >&2; exit 2; }
  tally="$out/tally.txt"
  [[ -f "$tally" ]] || { echo "stress-suite: $tally is missing: not a stress-suite output" >&2; exit 2; }
  began=$(sed -nE 's/^stress-suite: .* on commit ([0-9a-f]{40}).*/\1/p' "$tally" | head -n 1)
  [[ -n "$began" ]] || { echo "stress-suite: $tally names no commit (made before --continue existed)" >&2; exit 2; }
  if code_changed "$began"; then
    echo "stress-suite: the sources changed since commit $began, where $tally began; start a new tally" >&2
    exit 2
  fi
  setup="ctest -j$jobs ${ctest_args[*]:-} under stress-ng --cpu $cpu on commit"
  grep -qF -- "$setup" <(head -n 1 "$tally") ||
    { echo "stress-suite: $tally was made with other options: $(head -n 1 "$tally")" >&2; exit 2; }
  done_rounds=$(grep -cE '^round [0-9]+/' "$tally" || true)
  first=$((done_rounds + 1))
  [[ $first -le $rounds ]] || { echo "stress-suite: $tally already has $done_rounds of $rounds rounds" >&2; exit 2; }
else
  out="$root_dir/build/stress/$(date -u +%Y%m%dT%H%M%SZ)"
  mkdir -p "$out"
  tally="$out/tally.txt"
  began=$commit
  git diff --quiet HEAD -- . ':(exclude)docs' ':(exclude)results' ':(exclude)deploy/stress-suite.sh' ||
    echo "stress-suite: warning: uncommitted source changes; the tally names commit $commit but tests them too" >&2
fi

ns=""
stress_pid=""
ctest_pid=""
cleanup() {
  # Only what this script started: its ctest and stress-ng (by pid) and its namespace.
  if [[ -n "$ctest_pid" ]] && kill -0 "$ctest_pid" 2>/dev/null; then
    kill -TERM "$ctest_pid" 2>/dev/null || true
    wait "$ctest_pid" 2>/dev/null || true
  fi
  if [[ -n "$stress_pid" ]] && kill -0 "$stress_pid" 2>/dev/null; then
    kill -TERM "$stress_pid" 2>/dev/null || true
    wait "$stress_pid" 2>/dev/null || true
  fi
  if [[ -n "$ns" ]]; then ip netns del "$ns" 2>/dev/null || true; fi
}
trap cleanup EXIT
trap 'echo "stress-suite: interrupted" >&2; exit 130' INT TERM

run=()
if [[ $netns -eq 1 ]]; then
  if [[ $(id -u) -eq 0 ]] && command -v ip >/dev/null; then
    ns="hipode-stress-$$"
    ip netns add "$ns"
    ip netns exec "$ns" ip link set lo up
    # Ephemeral ports below every DDS domain's (7400 + 250 d): the tests use domains whose ports lie
    # in the kernel's default ephemeral range, where a socket of one test hears another's domain
    # (docs/bus.md, "Domains and ephemeral ports").
    ip netns exec "$ns" sysctl -q -w net.ipv4.ip_local_port_range="1024 7399"
    run=(ip netns exec "$ns")
  else
    echo "stress-suite: not root: rounds share the host's loopback with other runs (--no-netns implied)" >&2
  fi
fi

if [[ $cpu -gt 0 ]]; then
  stress-ng --cpu "$cpu" --timeout 0 --quiet &
  stress_pid=$!
fi

say() { echo "$*" | tee -a "$tally"; }
declare -A failures=()
clean=0
if [[ $first -eq 1 ]]; then
  say "stress-suite: $rounds round(s) of ctest -j$jobs ${ctest_args[*]:-} under stress-ng --cpu $cpu on commit $began$([[ -n $ns ]] && echo ", namespace $ns"); output in $out"
else
  # The rounds already run count as they were: clean ones, and each failure by name.
  clean=$(grep -cE '^round [0-9]+/[0-9]+: clean' "$tally" || true)
  while IFS= read -r name; do
    failures["$name"]=$((${failures["$name"]:-0} + 1))
  done < <(awk '/^round [0-9]+\/[0-9]+: FAILED/ {f = 1; next} /^round |^tally|^stress-suite/ {f = 0} f && /^    / {sub(/^    /, ""); print}' "$tally")
  say "stress-suite: continued at round $first of $rounds on commit $commit (same sources as $began)$([[ -n $ns ]] && echo ", namespace $ns")"
fi
for ((k = first; k <= rounds; ++k)); do
  dir="$out/round-$k"
  mkdir -p "$dir/test-logs"
  start=$(date +%s)
  # In the background and waited for, so a SIGTERM to this script is handled at once (cleanup
  # stops ctest, whose tests stop their own children).
  HIPODE_TEST_LOG_DIR="$dir/test-logs" HIPODE_TEST_KEEP_LOGS=failed \
    "${run[@]}" ctest --test-dir build --output-on-failure -j"$jobs" --timeout 600 --output-log "$dir/ctest.log" \
    "${ctest_args[@]}" >"$dir/output.txt" 2>&1 &
  ctest_pid=$!
  set +e
  wait "$ctest_pid"
  rc=$?
  set -e
  ctest_pid=""
  seconds=$(($(date +%s) - start))
  summary=$(grep -E "tests passed, [0-9]+ tests failed out of" "$dir/output.txt" | tail -n 1 || true)
  # ctest lists failures as "	  12 - Name (Failed)" after "The following tests FAILED:".
  mapfile -t failed < <(sed -n '/The following tests FAILED:/,$p' "$dir/output.txt" |
    sed -nE 's/^[[:space:]]*[0-9]+ - (.+) \(([^)]*)\)[[:space:]]*$/\1 (\2)/p' | sed -E 's/  # GetParam\(\) = .* (\([^)]*\))$/ \1/')
  if [[ $rc -eq 0 && -n "$summary" ]]; then
    clean=$((clean + 1))
    say "round $k/$rounds: clean, $summary, ${seconds} s"
  else
    [[ -n "$summary" ]] || summary="no test ran (ctest exit $rc, see output.txt)"
    say "round $k/$rounds: FAILED, $summary, ${seconds} s; logs: $dir"
    [[ ${#failed[@]} -gt 0 ]] || failed=("(no failed test named: $summary)")
    for name in "${failed[@]}"; do
      say "    $name"
      failures["$name"]=$((${failures["$name"]:-0} + 1))
    done
  fi
done

say "tally: $clean of $rounds rounds clean"
for name in "${!failures[@]}"; do say "    ${failures[$name]}x $name"; done
[[ $clean -eq $rounds ]]
