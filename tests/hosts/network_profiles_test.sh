#!/usr/bin/env bash
# Hosts.NetworkProfiles: the profiles for networks without multicast, across two network
# namespaces (a bridge between them) whose links have multicast off and no multicast route.
# A pattern stream of 20000 transitions must arrive complete and bit-exact with
#  - peers=<both addresses>: fastdds->fastdds, cyclone->cyclone, fastdds->cyclone, cyclone->fastdds;
#  - discovery-server=<h1>:11811 (fastdds discovery on h1): fastdds->fastdds;
# and must NOT arrive with --network any (multicast discovery has no way through), which shows
# the links really carry no multicast. A Cyclone participant on discovery-server is refused.
# Usage: network_profiles_test.sh BIN_DIR LOG_DIR [DOMAIN]. Root; exits 77 without it.
set -uo pipefail
bin=$1 logs=$2 domain=${3:-215}
here=$(cd "$(dirname "$0")" && pwd)
if [[ $(id -u) -ne 0 ]] || ! command -v ip >/dev/null; then
  echo "network_profiles_test: needs root and iproute2 for network namespaces"; exit 77
fi
source "$here/netns.sh"
logs=$(hosts_log_dir Hosts.NetworkProfiles "$logs")
echo "logs: $logs"
trap hosts_cleanup EXIT
set -e
hosts_make 2 "hnp$$-" 10.215.0
hosts_no_multicast
set +e
h1=${hosts_ns[0]} h2=${hosts_ns[1]}
peers=peers=10.215.0.1,10.215.0.2
status=0
seed=0

# run NAME WRITER_VENDOR READER_VENDOR NETWORK EXPECT(ok|none) [timeout]
run() {
  local name=$1 wv=$2 rv=$3 net=$4 expect=$5 timeout=${6:-60}
  seed=$((seed + 1))
  local report=$logs/$name.json t0=$SECONDS
  timeout $((timeout + 30)) ip netns exec "$h2" "$bin/hipode-verify-stream" --dds "$rv" --network "$net" --domain "$domain" \
    --pattern-seed $seed --timeout "$timeout" --json >"$report" 2>"$logs/$name.reader.log" &
  local reader=$!
  timeout $((timeout + 30)) ip netns exec "$h1" "$bin/hipode-send-pattern" --dds "$wv" --network "$net" --domain "$domain" \
    --seed $seed --transitions 20000 --wait-readers 1 --wait-readers-timeout "$timeout" --expect-readers 1 --linger "$timeout" \
    >"$logs/$name.writer.out" 2>"$logs/$name.writer.log"
  local wcode=$?
  wait "$reader"; local rcode=$?
  local got
  got=$(tail -n 1 "$report" 2>/dev/null | python3 -c '
import json, sys
try:
    r = json.load(sys.stdin)
except Exception:
    print("no-report"); sys.exit()
print("ok" if r.get("ok") and r.get("transitions_accepted") == 20000 and r.get("pattern_errors") == 0 else
      "received-%s" % r.get("transitions_accepted"))')
  if [[ $expect == ok && $got == ok && $wcode -eq 0 ]]; then
    echo "$name: $wv (10.215.0.1) -> $rv (10.215.0.2) on $net: 20000 transitions, complete and bit-exact ($((SECONDS - t0)) s)"
  elif [[ $expect == none && $got != ok && $wcode -ne 0 ]]; then
    echo "$name: $wv -> $rv on $net: nothing matched, as it must without multicast (writer exit $wcode, reader $got)"
  else
    echo "$name: $wv -> $rv on $net FAILED (expected $expect; writer exit $wcode, reader exit $rcode, $got); logs $logs/$name.*"
    tail -n 5 "$logs/$name.reader.log" "$logs/$name.writer.log"
    status=1
  fi
}

run peers-fast-fast fastdds fastdds "$peers" ok
run peers-cyclone-cyclone cyclone cyclone "$peers" ok
run peers-fast-cyclone fastdds cyclone "$peers" ok
run peers-cyclone-fast cyclone fastdds "$peers" ok
# A list of one host (h1): h1's writer learns of the reader from its announcements.
run peers-other-only fastdds cyclone peers=10.215.0.1 ok

# The server as the launcher starts it (deploy/launcher/pipeline.cpp): on UDP, leaving nothing in
# /dev/shm when stopped (Fast DDS's builtin transports left 5 segments a run).
qos=${HIPODE_QOS_DIR:-$here/../../deploy/qos}
shm_before=$(ls /dev/shm | grep '^\(sem\.\)\?fastrtps_' | sort)
timeout 200 ip netns exec "$h1" fastdds discovery -i 0 -l 10.215.0.1 -p 11811 -x "hipode_discovery_server@$qos/fastdds.xml" \
  >"$logs/discovery-server.out" 2>&1 &
server=$!
sleep 1
run discovery-server-fast-fast fastdds fastdds discovery-server=10.215.0.1:11811 ok
kill "$server" 2>/dev/null; wait "$server" 2>/dev/null
left=$(comm -13 <(echo "$shm_before") <(ls /dev/shm | grep '^\(sem\.\)\?fastrtps_' | sort))
if [[ -n $left ]]; then
  echo "discovery server: left Fast DDS shared memory in /dev/shm: $(echo $left)"; status=1
else
  echo "discovery server: nothing left in /dev/shm"
fi

# Cyclone cannot be a discovery-server client: refused at once, saying what to use.
out=$(ip netns exec "$h2" timeout 20 "$bin/hipode-verify-stream" --dds cyclone --network discovery-server=10.215.0.1:11811 \
  --domain "$domain" --timeout 5 --json 2>&1)
if [[ $? -ne 0 && $out == *"--network peers=ADDR"* ]]; then
  echo "cyclone on discovery-server: refused, naming peers= instead"
else
  echo "cyclone on discovery-server: NOT refused as it should be:"; echo "$out" | tail -n 5; status=1
fi
# A bad profile is named.
out=$("$bin/hipode-send-pattern" --network peers= --transitions 1 2>&1)
if [[ $? -ne 0 && $out == *"peers needs its list"* ]]; then echo "--network peers= : refused, naming the form"
else echo "--network peers= was not refused clearly:"; echo "$out" | tail -n 3; status=1; fi

# Without multicast, multicast discovery must find nothing (the check that the links carry none).
run any-without-multicast fastdds cyclone any none 8
if [[ $status -eq 0 && "${HIPODE_TEST_KEEP_LOGS:-}" == failed ]]; then rm -rf "$logs"; fi
exit $status
