#!/usr/bin/env bash
# Hosts.PipelineOverLossyLinks: tests/hosts/hosts.yaml over three network namespaces h1, h2, h3
# joined by a bridge (a fourth namespace), multicast off on every link, one hipode-launch --host
# per namespace (network: peers). Runs:
#   reference   no netem, every stage on Fast DDS                      (domain 214)
#   fastdds     on every link, both ends: loss 5%, delay 50 ms +- 10 ms, reorder 1% (216):
#               tc netem, or tests/hosts/lossy_hub.py where the kernel has no sch_netem
#   cyclone     the same, every stage and launcher on Cyclone DDS       (217)
#   cross       the same, vendors alternating across stages and hosts (218)
#   cut         cross, netem, and h1's link down for 10 s once shard 0 starts publishing (219)
#   discovery   every stage on Fast DDS, network {discovery_server: h1}: h1's launcher runs
#               `fastdds discovery`, the others are its clients (215)
# The cross mix alternates vendors along the streams (produce F, shard0 C, shard1 F, learn/a C,
# learn/b F; launchers h1 F, h2 C, h3 F), so every pairing crosses a link: F->C, F->F, C->C, C->F.
# Each: every launcher exits 0, every learner's counts reconcile with the producer and the shards
# (0 lost, 0 duplicated, digests), and the synthetic files and learners' metrics equal the
# reference's byte for byte (tests/hosts/check_run.py).
# Usage: hosts_test.sh BIN_DIR LOG_DIR [RUN...]. Root; exits 77 without it.
set -uo pipefail
bin=$1 logs=$2
shift 2
runs=("$@")
[[ ${#runs[@]} -gt 0 ]] || runs=(fastdds cyclone cross cut discovery)
here=$(cd "$(dirname "$0")" && pwd)
if [[ $(id -u) -ne 0 ]] || ! command -v ip >/dev/null || ! command -v tc >/dev/null; then
  echo "hosts_test: needs root, iproute2 and tc for network namespaces and netem"; exit 77
fi
source "$here/netns.sh"
logs=$(hosts_log_dir Hosts.PipelineOverLossyLinks "$logs")
echo "logs: $logs"
launchers=()
cleanup() {
  for pid in "${launchers[@]}"; do kill -TERM "$pid" 2>/dev/null; done
  sleep 1
  for pid in "${launchers[@]}"; do kill -KILL "$pid" 2>/dev/null; done
  hosts_cleanup
}
trap cleanup EXIT
set -e
hosts_make 3 "hh$$-" 10.214.0
hosts_no_multicast
set +e

# run NAME DOMAIN VENDORS(produce shard0 shard1 learn/a learn/b, launcher h1 h2 h3) [cut] [--set ...]
run_pipeline() {
  local name=$1 domain=$2 v=($3) cut=${4:-}
  shift 4 2>/dev/null || shift $#
  local dir=$logs/$name t0=$SECONDS i n=2
  while [[ -e $dir ]]; do dir=$logs/$name-$n; n=$((n + 1)); done  # a repeated run keeps its own folder
  mkdir -p "$dir"
  local sets=(--set "domain=$domain" --set "stages.produce.vendor=${v[0]}" --set "stages.augment/shard0.vendor=${v[1]}"
              --set "stages.augment/shard1.vendor=${v[2]}" --set "stages.learn/a.vendor=${v[3]}"
              --set "stages.learn/b.vendor=${v[4]}" "$@")
  launchers=()
  for i in 1 2 3; do
    timeout -k 10 160 ip netns exec "${hosts_ns[i-1]}" "$bin/hipode-launch" "$here/hosts.yaml" --host "h$i" \
      --run-dir "$dir/h$i" --dds "${v[4+i]}" --timeout 150 "${sets[@]}" >"$dir/launch-h$i.out" 2>"$dir/launch-h$i.err" &
    launchers+=($!)
  done
  if [[ -n $cut ]]; then
    # Mid-stream: shard 0 writes its file just before it publishes the same transitions.
    local waited=0
    while [[ ! -e $dir/h1/synthetic-shard0.hdf5 && $waited -lt 2400 ]]; do sleep 0.1; waited=$((waited + 1)); done
    if [[ -e $dir/h1/synthetic-shard0.hdf5 ]]; then
      hosts_link 1 down
      echo "  $name: h1's link down at $((SECONDS - t0)) s (shard 0 publishing), for 10 s"
      sleep 10
      hosts_link 1 up
    else
      echo "  $name: shard 0 never published; no cut made"
    fi
  fi
  local codes=() failed=0
  for i in 0 1 2; do
    wait "${launchers[i]}"; codes+=($?)
    [[ ${codes[i]} -eq 0 ]] || failed=1
  done
  launchers=()
  echo "$name: launchers exited ${codes[*]} after $((SECONDS - t0)) s (vendors ${v[*]})"
  if [[ $failed -ne 0 ]]; then
    for i in 1 2 3; do echo "  --- h$i launcher, last lines:"; tail -n 6 "$dir/launch-h$i.err"; done
  fi
  return $failed
}

status=0
all_fast="fastdds fastdds fastdds fastdds fastdds fastdds fastdds fastdds"
all_cyclone="cyclone cyclone cyclone cyclone cyclone cyclone cyclone cyclone"
cross="fastdds cyclone fastdds cyclone fastdds cyclone fastdds cyclone"
if ! run_pipeline reference 214 "$all_fast" || ! python3 "$here/check_run.py" "$logs/reference"; then
  echo "the reference run (no netem) failed; logs $logs/reference"; exit 1
fi
if ! hosts_impair 5 50 10 1 "$logs/impairment.json"; then echo "cannot impair the links"; exit 1; fi
echo "impairment: $hosts_impairment"
for r in "${runs[@]}"; do
  # Within ctest's deadline (600 s), so the EXIT trap still removes the namespaces.
  if [[ $SECONDS -gt 380 ]]; then echo "$r: NOT RUN, $SECONDS s spent already (budget 380 s)"; status=1; continue; fi
  case $r in
    fastdds) run_pipeline fastdds 216 "$all_fast" ;;
    cyclone) run_pipeline cyclone 217 "$all_cyclone" ;;
    cross) run_pipeline cross 218 "$cross" ;;
    cut) run_pipeline cut 219 "$cross" cut ;;
    discovery) run_pipeline discovery 215 "$all_fast" "" --set "network={discovery_server: h1}" ;;
    *) echo "unknown run $r"; status=1; continue ;;
  esac
  code=$?
  last=$(ls -td "$logs/$r" "$logs/$r"-* 2>/dev/null | head -n 1)
  if ! python3 "$here/check_run.py" "$last" "$logs/reference" || [[ $code -ne 0 ]]; then
    echo "$r: FAILED (logs $last)"; status=1
  fi
done
# What the impairment did (frames lost on link crossings, sent at once, ...).
hosts_impair_off
if [[ -s $logs/impairment.json ]]; then echo "impairment counts: $(cat "$logs/impairment.json")"
else ip -n "${hosts_ns[0]}" -s qdisc show dev eth0 2>/dev/null | head -n 3; fi
if [[ $status -eq 0 && "${HIPODE_TEST_KEEP_LOGS:-}" == failed ]]; then rm -rf "$logs"; fi
exit $status
