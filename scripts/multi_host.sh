#!/usr/bin/env bash
# Run one team on two "hosts": two network namespaces joined by a veth pair, each with its
# own /dev/shm (so DDS cannot take a shared-memory short cut between them), discovery and
# data over the veth only (issue 13, item 12). Host A (10.77.<k>.1) runs the recorder,
# fault injector, reference, topology manager and agents 1..SPLIT; host B (10.77.<k>.2)
# runs agents SPLIT+1..N in one process. Needs root (ip netns); everything it creates is
# removed on exit. docs/multi_host.md says how to do the same on real machines.
set -euo pipefail

usage() {
    cat <<'TXT'
usage: scripts/multi_host.sh [--discovery multicast|server] [--scenario FILE] [--duration S]
                             [--out DIR] [--split K]

  --discovery multicast  plain DDS discovery (multicast on the veth; the default)
  --discovery server     a Fast DDS discovery server on host A (fast-discovery-server),
                         every node its client (ROS_DISCOVERY_SERVER)
  --split K              host A runs agents 1..K, host B the rest (default N / 2)

Prints the run's headline and the bytes that crossed the veth; exit as run_formation.sh.
TXT
}

REPO=$(cd -P -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd)
discovery=multicast
scenario="$REPO/params/default.yaml"
duration=""
out=""
split=""
while [ "$#" -gt 0 ]; do
    case "$1" in
        --discovery) discovery=${2:?--discovery needs multicast or server}; shift 2 ;;
        --scenario) scenario=${2:?--scenario needs a file}; shift 2 ;;
        --duration) duration=${2:?--duration needs seconds}; shift 2 ;;
        --out) out=${2:?--out needs a directory}; shift 2 ;;
        --split) split=${2:?--split needs a number}; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "multi_host.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
    esac
done
case "$discovery" in
    multicast|server) ;;
    *) echo "multi_host.sh: --discovery must be multicast or server, got $discovery" >&2
       exit 2 ;;
esac
if ! ip netns list >/dev/null 2>&1 || [ "$(id -u)" -ne 0 ]; then
    echo "multi_host.sh: needs root and ip netns (network namespaces)" >&2
    exit 2
fi

# shellcheck source=scripts/ros_env.sh
. "$REPO/scripts/ros_env.sh"
ft_setup >/dev/null
info=$( ft_exec ft-formation info "$scenario" ${duration:+--duration "$duration"} ) || exit 2
read -r name n_agents run_s <<<"$info"
split=${split:-$(( n_agents / 2 ))}
if [ "$split" -lt 1 ] || [ "$split" -ge "$n_agents" ]; then
    echo "multi_host.sh: --split must be in 1..$(( n_agents - 1 )), got $split" >&2
    exit 2
fi
out=${out:-$REPO/runs/${name}_multi_host_$discovery}
mkdir -p "$out/logs"
out=$(cd -P -- "$out" && pwd)

# Names and a subnet of this run's own (several runs may share the machine).
tag=$$
net=$(( tag % 200 + 20 ))
host_a="ft_a_$tag"
host_b="ft_b_$tag"
ip_a="10.77.$net.1"
ip_b="10.77.$net.2"
b_pid=""
server_pid=""
cleanup() {
    trap - EXIT INT TERM
    local pid
    for pid in $b_pid $server_pid; do kill -INT "$pid" 2>/dev/null || true; done
    for _ in $(seq 50); do
        local alive=0
        for pid in $b_pid $server_pid; do kill -0 "$pid" 2>/dev/null && alive=1; done
        [ "$alive" -eq 0 ] && break
        sleep 0.1
    done
    for pid in $b_pid $server_pid; do
        kill -KILL "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
    # Whatever still runs inside a host (the agent behind the netns/unshare wrappers,
    # which $b_pid need not be) goes with it: found leaking, loading later tests.
    local host
    for host in "$host_a" "$host_b"; do
        ip netns pids "$host" 2>/dev/null | xargs -r kill -INT 2>/dev/null || true
    done
    sleep 0.5
    for host in "$host_a" "$host_b"; do
        ip netns pids "$host" 2>/dev/null | xargs -r kill -KILL 2>/dev/null || true
    done
    ip netns del "$host_a" 2>/dev/null || true
    ip netns del "$host_b" 2>/dev/null || true
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

ip netns add "$host_a"
ip netns add "$host_b"
ip link add "veth_a$tag" netns "$host_a" type veth peer name "veth_b$tag" netns "$host_b"
ip -n "$host_a" addr add "$ip_a/24" dev "veth_a$tag"
ip -n "$host_b" addr add "$ip_b/24" dev "veth_b$tag"
for host in "$host_a" "$host_b"; do
    ip -n "$host" link set lo up
done
ip -n "$host_a" link set "veth_a$tag" up
ip -n "$host_b" link set "veth_b$tag" up
# DDS discovery multicasts to 239.255.0.1: route multicast over the veth.
ip -n "$host_a" route add 224.0.0.0/4 dev "veth_a$tag"
ip -n "$host_b" route add 224.0.0.0/4 dev "veth_b$tag"

# Discovery over the subnet (the veth is the only network a namespace has).
export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}
unset ROS_LOCALHOST_ONLY
if [ "$discovery" = server ]; then
    server=$(command -v fast-discovery-server || true)
    [ -n "$server" ] || { echo "multi_host.sh: fast-discovery-server not found" >&2; exit 2; }
    # The wheel's binary finds its libraries only beside the venv's lib and the wheel's
    # bundled ones (ros_fastrtps.libs); a /opt/ros install needs neither.
    libs=$(python3 -c 'import sys, pathlib; p = pathlib.Path(sys.prefix);
print(":".join(str(d) for d in [p / "lib", *p.glob("lib/python3*/site-packages/ros_fastrtps.libs")]))')
    LD_LIBRARY_PATH="$libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" \
        ip netns exec "$host_a" "$server" -i 0 -l "$ip_a" -p 11811 \
        >"$out/logs/discovery_server.log" 2>&1 &
    server_pid=$!
    export ROS_DISCOVERY_SERVER="$ip_a:11811"
    sleep 1
    kill -0 "$server_pid" 2>/dev/null || {
        echo "multi_host.sh: the discovery server did not start:" >&2
        tail -n 3 "$out/logs/discovery_server.log" >&2
        exit 1
    }
fi

# in_host HOST CMD...: run CMD in HOST's network namespace with a /dev/shm of its own.
in_host() {
    local host=$1
    shift
    ip netns exec "$host" unshare --mount --propagation private \
        bash -c 'mount -t tmpfs tmpfs /dev/shm && exec "$@"' in_host "$@"
}

common=(-p "scenario:=$scenario")
[ -n "$duration" ] && common+=(-p "duration:=$duration")
ids=$(seq -s, $(( split + 1 )) "$n_agents")
echo "multi-host run of $name: host A ($ip_a) agents 1-$split, host B ($ip_b) agents" \
     "$(( split + 1 ))-$n_agents, discovery $discovery"
in_host "$host_b" bash -c '. "$1/scripts/ros_env.sh"; shift; ft_exec "$@"' _ "$REPO" \
    agent --ros-args -p "agent_ids:=[$ids]" "${common[@]}" >"$out/logs/host_b.log" 2>&1 &
b_pid=$!

status=0
in_host "$host_a" bash "$REPO/scripts/run_formation.sh" --scenario "$scenario" \
    ${duration:+--duration "$duration"} --out "$out" --agents "1-$split" \
    --one-process-per-agent || status=$?
crossed=$(ip -n "$host_a" -s -j link show "veth_a$tag" 2>/dev/null \
          | python3 -c 'import json,sys; s=json.load(sys.stdin)[0]["stats64"];
print(s["rx"]["bytes"], s["tx"]["bytes"])' || echo "? ?")
read -r rx tx <<<"$crossed"
echo "veth of host A: received $rx bytes, sent $tx bytes"
printf '{"discovery": "%s", "split": %s, "veth_rx_bytes": %s, "veth_tx_bytes": %s}\n' \
    "$discovery" "$split" "${rx/\?/null}" "${tx/\?/null}" >"$out/multi_host.json"
exit "$status"
