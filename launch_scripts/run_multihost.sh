#!/usr/bin/env bash
# run_multihost.sh: one run of the system with the plant, the FOC and the controller each on its own
# (virtual) host: a network namespace with one veth link to a bridge; with --deployment drive, two hosts:
# the drive (the plant and the FOC in one process) and the controller. The bridge sits in one more
# namespace, the "operator's" host, which runs run_system.py and the recorder. DDS discovers by
# multicast and delivers by UDP over these links (shared memory off: FASTDDS_BUILTIN_TRANSPORTS=UDPv4).
# Nothing is added to the namespace this script is started in: every address, link and route lives in
# the namespaces it creates, no namespace has a route beyond its subnet, and all of them are deleted
# on every exit (normal end, failure, SIGINT, SIGTERM).
#
# Usage (as root): launch_scripts/run_multihost.sh [run_system.py options, e.g. --duration 1 --out DIR]
# SC_NETNS_TAG sets the prefix of the namespaces (default sc<pid>).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
tag=${SC_NETNS_TAG:-sc$$}
subnet=10.77.0  # /24 inside the namespaces only
hub="$tag-hub"
deployment=processes
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  if [ "${args[i]}" = "--deployment" ]; then deployment=${args[i + 1]:-}; fi
done
case "$deployment" in
  processes) hosts=(plant foc controller) ;;
  drive) hosts=(drive controller) ;;
  *) echo "run_multihost: --deployment must be processes (a host per node) or drive (two hosts), got '$deployment'" >&2
     exit 2 ;;
esac
created=()

cleanup() {
  local status=$?
  trap - EXIT INT TERM
  for ns in "${created[@]}"; do
    local pids
    pids=$(ip netns pids "$ns" 2>/dev/null || true)
    if [ -n "$pids" ]; then
      # shellcheck disable=SC2086
      kill -KILL $pids 2>/dev/null || true
    fi
    ip netns del "$ns" 2>/dev/null || true
  done
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

if [ "$(id -u)" -ne 0 ]; then
  echo "run_multihost: needs root (ip netns)" >&2
  exit 2
fi
for ns in "$hub" "${hosts[@]/#/$tag-}"; do
  if ip netns list | grep -qw -- "$ns"; then
    echo "run_multihost: network namespace $ns exists already (another run, or a killed one: ip netns del $ns)" >&2
    exit 2
  fi
done

netns_add() { ip netns add "$1"; created+=("$1"); ip -n "$1" link set lo up; }

netns_add "$hub"
ip -n "$hub" link add br0 type bridge mcast_snooping 0
ip -n "$hub" addr add "$subnet.1/24" dev br0
ip -n "$hub" link set br0 up
ip -n "$hub" route add 224.0.0.0/4 dev br0  # DDS discovery multicast, on the bridge only
n=2
for host in "${hosts[@]}"; do
  ns="$tag-$host"
  netns_add "$ns"
  ip -n "$hub" link add "p-$host" type veth peer name eth0 netns "$ns"
  ip -n "$hub" link set "p-$host" master br0 up
  ip -n "$ns" addr add "$subnet.$n/24" dev eth0
  ip -n "$ns" link set eth0 up
  ip -n "$ns" route add 224.0.0.0/4 dev eth0
  n=$((n + 1))
done
for ns in "$hub" "${hosts[@]/#/$tag-}"; do
  echo "run_multihost: routes of $ns: $(ip -n "$ns" route show | tr '\n' ';')"
done

set +u  # the colcon setup scripts read unset variables
# shellcheck disable=SC1091
. "$here/../env.sh"
set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET  # across the bridge (not localhost only)
unset ROS_LOCALHOST_ONLY ROS_STATIC_PEERS
export FASTDDS_BUILTIN_TRANSPORTS=UDPv4  # no shared-memory shortcut between the "hosts"

# run_system.py runs in the background so that a signal to this script reaches it at once: it then stops
# the nodes, keeps the bag readable and writes run.json, before the namespaces go.
netns_args=()
for host in "${hosts[@]}"; do netns_args+=(--netns "$host=$tag-$host"); done
ip netns exec "$hub" python "$here/run_system.py" --deployment "$deployment" "${netns_args[@]}" "$@" &
child=$!
trap 'kill -INT "$child" 2>/dev/null || true' INT
trap 'kill -TERM "$child" 2>/dev/null || true' TERM
status=0
while :; do
  wait "$child" && status=0 || status=$?
  kill -0 "$child" 2>/dev/null || break  # wait returned for a signal: the run is still stopping
done
trap 'exit 130' INT
trap 'exit 143' TERM

for host in "${hosts[@]}"; do
  stats=$(ip -n "$tag-$host" -s link show eth0 | awk '/RX:/{getline; rx=$1} /TX:/{getline; tx=$1} END{print rx, tx}')
  echo "run_multihost: $host eth0 rx_bytes ${stats% *} tx_bytes ${stats#* }"
done
exit "$status"
