#!/usr/bin/env bash
# Moves a test-pattern stream between separate processes for each vendor pair
# and prints what the reader verified. Usage: deploy/bus-demo.sh [transitions] [batch]
set -euo pipefail
cd "$(dirname "$0")/.."
transitions=${1:-500000}
batch=${2:-256}
bin=build/bin
out=runs/bus-demo/$(date +%Y%m%d-%H%M%S)
mkdir -p "$out"
domain=${HIPODE_DDS_DOMAIN:-42}
printf '%-10s %-10s %12s %10s %14s %10s %10s\n' writer reader transitions complete "transitions/s" MB/s repaired
for pair in "fastdds fastdds" "cyclone cyclone" "fastdds cyclone" "cyclone fastdds"; do
  set -- $pair
  "$bin/hipode-verify-stream" --dds "$2" --domain "$domain" --pattern-seed 11 --json --name demo-reader \
    >"$out/$1-$2.reader.json" 2>"$out/$1-$2.reader.log" &
  reader=$!
  "$bin/hipode-send-pattern" --dds "$1" --domain "$domain" --seed 11 --transitions "$transitions" --batch "$batch" \
    --wait-readers 1 --expect-readers 1 --json --name demo-writer >"$out/$1-$2.writer.json" 2>"$out/$1-$2.writer.log"
  wait "$reader" || true
  tail -n 1 "$out/$1-$2.reader.json" | python3 -c '
import json, sys
r = json.load(sys.stdin)
w = r["writers"][0] if r["writers"] else {}
print("%-10s %-10s %12d %10s %14.0f %10.1f %10d" % (sys.argv[1], sys.argv[2], r["transitions_accepted"],
      "yes" if r["ok"] else "NO", r["transitions_per_s"], r["megabytes_per_s"], w.get("retransmissions", 0)))
' "$1" "$2"
done
echo "reports and logs: $out"
