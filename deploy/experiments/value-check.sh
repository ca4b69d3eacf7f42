#!/bin/bash
# The value check of an experiment (docs/evidence.md, "Does argmax V pick better next states?"):
# for each dataset whose HIPODE augmenter and TD3+BC policies exist in work/<experiment>/, does the
# augmenter's V rank its candidate next states by their true return? hipode-value-check
# (augmenters/README.md, "Value check") with yardstick policies TD3+BC real only seed 0 and TD3+BC
# HIPODE seed 1; records land in results/<experiment>/value-check/ (commit them).
# Usage: deploy/experiments/value-check.sh [DATASET...]   (default: every dataset that has both)
# Env: EXPERIMENT (evidence), WORK (work: the folder of work/<experiment>/), HIPODE_BIN (default
# build/bin), STATES (1000), HORIZON (100), SMOOTHING (1: G from one rollout;
# N: the mean of N, records named ...-smoothedN.json), POLICIES ("real/s0 hipode/s1"), CANDIDATES (the
# run's K; else records named ...-kK.json), CONDITION (hipode: the augmenter of another HIPODE-method
# condition, e.g. clip1, records named ...-<condition>.json). Skips a record that exists.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${HIPODE_BIN:-build/bin}
experiment=${EXPERIMENT:-evidence}
work=${WORK:-work}
out_dir=results/$experiment/value-check
mkdir -p "$out_dir"
datasets=("$@")
if [ ${#datasets[@]} -eq 0 ]; then
  for run in $work/$experiment/augment/*/"${CONDITION:-hipode}"-a0; do datasets+=("$(basename "$(dirname "$run")")"); done
fi
for ds in "${datasets[@]}"; do
  condition=${CONDITION:-hipode}
  run=$work/$experiment/augment/$ds/$condition-a0
  for policy in ${POLICIES:-real/s0 hipode/s1}; do
    ckpt=$work/$experiment/runs/$ds/td3bc/$policy/policy.ckpt
    smoothing=${SMOOTHING:-1}
    suffix=""
    [ "$condition" != hipode ] && suffix="-$condition"
    [ "$smoothing" -gt 1 ] && suffix="-smoothed$smoothing"
    candidates=()
    [ -n "${CANDIDATES:-}" ] && { candidates=(--candidates "$CANDIDATES"); suffix="$suffix-k$CANDIDATES"; }
    out=$out_dir/$ds-td3bc-${policy/\//-}$suffix.json
    if [ -s "$out" ]; then echo "$out: exists"; continue; fi
    if [ ! -f "$run/augmenter.ckpt" ] || [ ! -f "$ckpt" ]; then
      echo "$ds $policy: no $run/augmenter.ckpt or $ckpt yet (run the experiment first); skipped" >&2
      continue
    fi
    echo "$ds, yardstick TD3+BC $policy ..."
    "$bin/hipode-value-check" --run "$run" --policy "$ckpt" --states "${STATES:-1000}" --horizon "${HORIZON:-100}" \
      --smoothing "$smoothing" "${candidates[@]}" --json > "$out.tmp"
    mv "$out.tmp" "$out"
  done
done
