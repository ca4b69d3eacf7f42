#!/usr/bin/env bash
# Two hosts on one machine: two network namespaces joined by a veth pair, a
# writer in one and a reader in the other, both with --network any (every
# interface, multicast discovery), for each cross-vendor pair. Shows that DDS
# itself carries a stream between machines, intact and accounted.
# Usage: two_hosts_test.sh BIN_DIR LOG_ROOT. Logs go to $HIPODE_TEST_LOG_DIR (else LOG_ROOT)
# /Bus.TwoHostsOverVeth, or .attempt2, 3, ... if an earlier attempt left that (as make_log_dir in
# tests/support/process.cpp); removed on success if HIPODE_TEST_KEEP_LOGS=failed.
# Needs root (ip netns); exits 77 (ctest: skipped) without it.
set -euo pipefail
bin=$1
root=${HIPODE_TEST_LOG_DIR:-$2}
mkdir -p "$root"
logs="$root/Bus.TwoHostsOverVeth"
attempt=1
until mkdir "$logs" 2>/dev/null; do attempt=$((attempt + 1)); logs="$root/Bus.TwoHostsOverVeth.attempt$attempt"; done
echo "logs: $logs"
if [[ $(id -u) -ne 0 ]] || ! command -v ip >/dev/null; then
  echo "two_hosts_test: needs root and iproute2 for network namespaces"
  exit 77
fi
a=hipode_a_$$ b=hipode_b_$$ va=hpa$$ vb=hpb$$
cleanup() { ip netns del "$a" 2>/dev/null || true; ip netns del "$b" 2>/dev/null || true; }
trap cleanup EXIT
ip netns add "$a"
ip netns add "$b"
ip link add "$va" type veth peer name "$vb"
ip link set "$va" netns "$a"
ip link set "$vb" netns "$b"
ip -n "$a" addr add 10.213.7.1/24 dev "$va"
ip -n "$b" addr add 10.213.7.2/24 dev "$vb"
for ns in "$a" "$b"; do ip -n "$ns" link set lo up; done
ip -n "$a" link set "$va" up multicast on
ip -n "$b" link set "$vb" up multicast on
ip -n "$a" route add 224.0.0.0/4 dev "$va"
ip -n "$b" route add 224.0.0.0/4 dev "$vb"

status=0
for pair in "fastdds cyclone" "cyclone fastdds"; do
  set -- $pair
  report="$logs/$1-to-$2.json"
  ip netns exec "$b" "$bin/hipode-verify-stream" --dds "$2" --network any --domain 3 --pattern-seed 4 \
    --timeout 90 --json >"$report" 2>"$logs/$1-to-$2.reader.log" &
  reader=$!
  ip netns exec "$a" "$bin/hipode-send-pattern" --dds "$1" --network any --domain 3 --seed 4 --transitions 100000 \
    --wait-readers 1 --expect-readers 1 --linger 60 >"$logs/$1-to-$2.writer.out" 2>"$logs/$1-to-$2.writer.log" || true
  if wait "$reader" && tail -n 1 "$report" | python3 -c '
import json, sys
r = json.load(sys.stdin)
sys.exit(0 if r["ok"] and r["transitions_accepted"] == 100000 and r["pattern_errors"] == 0 else 1)'; then
    echo "$1 (10.213.7.1) -> $2 (10.213.7.2): 100000 transitions, complete and bit-exact"
  else
    echo "$1 -> $2 across namespaces FAILED; reader log:"
    tail -n 20 "$logs/$1-to-$2.reader.log"
    status=1
  fi
done
if [[ $status -eq 0 && "${HIPODE_TEST_KEEP_LOGS:-}" == failed ]]; then rm -rf "$logs"; fi
exit $status
