#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz/ with clang (-fsanitize=fuzzer,address,undefined) into
# build-fuzz/ and runs each for a bounded time, its corpus seeded from the tests' and deploy's files.
#   deploy/fuzz.sh            # 60 s per target
#   deploy/fuzz.sh 20         # 20 s per target
#   deploy/fuzz.sh 300 fuzz_checkpoint   # one target
#   deploy/fuzz.sh --ci       # what CI runs: seed 1, a fixed number of inputs per target (about 20 s
#                             # each here), from the seed corpus alone: the same inputs every time
# Prints executions, corpus size and findings per target; exits 1 if any target found something
# (the crashing input is kept in build-fuzz/findings/<target>/ and named). A finding, once fixed,
# goes to tests/fuzz/regressions/<target>/ (the normal suite replays it: FuzzRegressions.*).
set -euo pipefail
cd "$(dirname "$0")/.."
ci=0
if [[ "${1:-}" == "--ci" ]]; then ci=1; shift; fi
seconds="${1:-60}"
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(fuzz_validate_batch fuzz_checkpoint fuzz_pipeline_yaml fuzz_experiment_yaml fuzz_qos_yaml
                                    fuzz_d4rl_reader fuzz_stream_reader fuzz_recipe_yaml fuzz_dashboard)
command -v clang++ >/dev/null || { echo "fuzz: clang++ is missing (apt-get install clang)" >&2; exit 2; }
CC=clang CXX=clang++ cmake -S tests/fuzz -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build-fuzz -j"$(nproc 2>/dev/null || echo 2)" --target "${targets[@]}" >/dev/null

seed() {  # target -> the files its corpus starts from
  case "$1" in
    fuzz_checkpoint) ls tests/nn/data/*.ckpt deploy/behaviour/*/actor-s*.ckpt 2>/dev/null | head -8 ;;
    fuzz_pipeline_yaml) ls deploy/pipelines/*.yaml tests/pipeline/pipelines/*.yaml ;;
    fuzz_experiment_yaml) ls deploy/experiments/*.yaml tests/fuzz/seeds/experiment/*.yaml ;;
    fuzz_qos_yaml) ls deploy/qos/*.yaml ;;
    fuzz_recipe_yaml) ls deploy/datasets/*.yaml ;;
    fuzz_dashboard) ls results/evidence-2026-12-16/hopper-medium-replay/td3bc/real/*.json 2>/dev/null | head -3 ;;
    *) ;;
  esac
}

found=0
printf '%-22s %10s %12s %8s %s\n' target seconds executions corpus findings
for t in "${targets[@]}"; do
  corpus=build-fuzz/corpus/$t findings=build-fuzz/findings/$t
  if [[ $ci -eq 1 ]]; then rm -rf "$corpus"; fi
  mkdir -p "$corpus" "$findings"
  while read -r f; do [[ -n "$f" ]] && cp -n "$f" "$corpus/" ; done < <(seed "$t")
  log=build-fuzz/$t.log
  set +e
  if [[ $ci -eq 1 ]]; then
    case "$t" in
      fuzz_validate_batch) budget=(-runs=300000) ;;
      fuzz_d4rl_reader) budget=(-runs=2500) ;;   # each input writes an HDF5 file: about 100 a second
      *) budget=(-runs=20000) ;;
    esac
    budget+=(-seed=1 -reload=0)
    seconds="-"
  else
    budget=(-max_total_time="$seconds")
  fi
  # CI: no address randomization either (libFuzzer's compare tables hash addresses), and scratch
  # files of a fixed name (tests/fuzz/fuzz_input_file.hpp: a pid in the path is other coverage), so
  # the run repeats.
  runner=()
  scratch=/dev/shm/hipode-fuzz-$$-$t
  [[ $ci -eq 1 ]] && command -v setarch >/dev/null && runner=(setarch "$(uname -m)" -R)
  [[ $ci -eq 1 ]] && scratch=/dev/shm/hipode-fuzz-ci-$t
  HIPODE_FUZZ_SCRATCH="$scratch" "${runner[@]}" build-fuzz/$t "$corpus" "${budget[@]}" -artifact_prefix="$findings/" \
    -max_len=65536 -print_final_stats=1 > "$log" 2>&1
  rc=$?
  rm -rf "$scratch".* "$scratch"-*
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  n_findings=$(ls "$findings" | wc -l)
  printf '%-22s %10s %12s %8s %s\n' "$t" "$seconds" "$execs" "$(ls "$corpus" | wc -l)" \
    "$([[ $rc -eq 0 ]] && echo none || echo "FOUND (exit $rc): $(ls "$findings" | head -3 | tr '\n' ' ')see $log")"
  [[ $rc -eq 0 ]] || found=1
done
exit $found
