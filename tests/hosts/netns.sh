# Shared by the Hosts.* tests (sourced): N network namespaces joined by a bridge in a further
# namespace, each with a veth pair; everything made here is removed by hosts_cleanup (the
# caller's EXIT trap), even on failure.
#   hosts_make N PREFIX SUBNET   -> namespaces ${PREFIX}1..N at SUBNET.1..N/24, bridge ns ${PREFIX}br
#   hosts_no_multicast           -> multicast off on every link, no 224.0.0.0/4 route
#   hosts_impair LOSS% DELAYms JITTERms REORDER%  -> on both ends of every link: tc netem if the
#                                   kernel has sch_netem, else tests/hosts/lossy_hub.py in place of
#                                   the bridge (the same impairments, in user space)
#   hosts_link N up|down         -> the bridge-side end of host N's link
#   hosts_log_dir TEST LOG_DIR   -> a fresh log folder (prints it; never an earlier run's)
hosts_made=()
hosts_hub=
hosts_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
hosts_cleanup() {
  if [[ -n $hosts_hub ]]; then kill -TERM "$hosts_hub" 2>/dev/null; wait "$hosts_hub" 2>/dev/null; fi
  for ns in "${hosts_made[@]}"; do ip netns del "$ns" 2>/dev/null || true; done
}
hosts_make() {
  local n=$1 prefix=$2 subnet=$3 i
  hosts_br=${prefix}br
  ip netns add "$hosts_br"; hosts_made+=("$hosts_br")
  ip -n "$hosts_br" link set lo up
  ip -n "$hosts_br" link add br0 type bridge
  ip -n "$hosts_br" link set br0 up
  hosts_ns=()
  for ((i = 1; i <= n; ++i)); do
    local ns=${prefix}$i
    ip netns add "$ns"; hosts_made+=("$ns")
    hosts_ns+=("$ns")
    ip link add "h$i-$$" type veth peer name "b$i-$$"
    ip link set "h$i-$$" netns "$ns"
    ip link set "b$i-$$" netns "$hosts_br"
    ip -n "$ns" link set "h$i-$$" name eth0
    ip -n "$hosts_br" link set "b$i-$$" name "port$i"
    ip -n "$ns" addr add "$subnet.$i/24" dev eth0
    ip -n "$ns" link set lo up
    ip -n "$ns" link set eth0 up
    ip -n "$hosts_br" link set "port$i" master br0 up
  done
}
hosts_no_multicast() {
  local i
  for ((i = 1; i <= ${#hosts_ns[@]}; ++i)); do
    ip -n "${hosts_ns[i-1]}" link set eth0 multicast off
    ip -n "$hosts_br" link set "port$i" multicast off
    ip -n "${hosts_ns[i-1]}" route del 224.0.0.0/4 2>/dev/null || true
  done
  ip -n "$hosts_br" link set br0 multicast off
}
hosts_have_netem() {
  ip netns exec "$hosts_br" tc qdisc add dev br0 root netem delay 1ms 2>/dev/null || return 1
  ip netns exec "$hosts_br" tc qdisc del dev br0 root
}
# hosts_impair LOSS DELAY JITTER REORDER [STATS_FILE]: numbers without units (percent, ms).
hosts_impair() {
  local loss=$1 delay=$2 jitter=$3 reorder=$4 stats=${5:-/dev/null} i ports=()
  if hosts_have_netem; then
    hosts_impairment="tc netem loss $loss% delay ${delay}ms ${jitter}ms reorder $reorder%"
    for ((i = 1; i <= ${#hosts_ns[@]}; ++i)); do
      ip netns exec "${hosts_ns[i-1]}" tc qdisc replace dev eth0 root netem loss "$loss%" delay "${delay}ms" "${jitter}ms" reorder "$reorder%" || return 1
      ip netns exec "$hosts_br" tc qdisc replace dev "port$i" root netem loss "$loss%" delay "${delay}ms" "${jitter}ms" reorder "$reorder%" || return 1
    done
    return 0
  fi
  hosts_impairment="lossy_hub.py (no sch_netem in this kernel): loss $loss% delay ${delay}ms +- ${jitter}ms reorder $reorder% per link crossing"
  for ((i = 1; i <= ${#hosts_ns[@]}; ++i)); do
    ip -n "$hosts_br" link set "port$i" nomaster || return 1
    ports+=("port$i")
  done
  ip netns exec "$hosts_br" python3 "$hosts_dir/lossy_hub.py" --loss "$loss" --delay "$delay" --jitter "$jitter" \
    --reorder "$reorder" --stats "$stats" "${ports[@]}" &
  hosts_hub=$!
  sleep 0.5
  kill -0 "$hosts_hub" 2>/dev/null
}
hosts_impair_off() {
  local i
  if [[ -n $hosts_hub ]]; then
    kill -TERM "$hosts_hub" 2>/dev/null; wait "$hosts_hub" 2>/dev/null; hosts_hub=
    for ((i = 1; i <= ${#hosts_ns[@]}; ++i)); do ip -n "$hosts_br" link set "port$i" master br0; done
  fi
  for ((i = 1; i <= ${#hosts_ns[@]}; ++i)); do
    ip netns exec "${hosts_ns[i-1]}" tc qdisc del dev eth0 root 2>/dev/null || true
    ip netns exec "$hosts_br" tc qdisc del dev "port$i" root 2>/dev/null || true
  done
}
hosts_link() { ip -n "$hosts_br" link set "port$1" "$2"; }

# hosts_log_dir TEST LOG_DIR: makes and prints a fresh log folder that never overwrites an earlier
# run's (as make_log_dir in tests/support/process.cpp): $HIPODE_TEST_LOG_DIR/TEST when deploy/test.sh
# or stress-suite.sh set it, else LOG_DIR; a later attempt gets .attempt2, 3, ... A passing run's
# folder is removed by the test if HIPODE_TEST_KEEP_LOGS=failed.
hosts_log_dir() {
  local base=$2 dir attempt=1
  [[ -n "${HIPODE_TEST_LOG_DIR:-}" ]] && base="$HIPODE_TEST_LOG_DIR/$1"
  mkdir -p "$(dirname "$base")"
  dir=$base
  until mkdir "$dir" 2>/dev/null; do attempt=$((attempt + 1)); dir="$base.attempt$attempt"; done
  echo "$dir"
}
