#!/usr/bin/env bash
# Run a whole formation scenario as separate ROS 2 processes, the way a user would by hand:
# one `ros2 run ft_formation <executable> --ros-args ...` per node (where `ros2` is missing,
# the same executable that `ros2 run` would start). Leaves runs/<name>/ with the MCAP bag,
# summary.json and formation.png, and stops every process it started, by pid, on exit,
# error or Ctrl-C.
set -euo pipefail

usage() {
    cat <<'TXT'
usage: scripts/run_formation.sh [--scenario FILE] [--duration S] [--out DIR] [--start-delay S]
                                [--team-wait S]
                                [--no-live-faults] [--agents-per-process K | --one-process-per-agent]
                                [--telemetry-every K] [--agents FIRST-LAST]
                                [--restart [--restart-timeout S]]
                                [--vehicle-node [--odometry POS VEL]]

  --scenario FILE   scenario file (default params/default.yaml)
  --duration S      run length in seconds (default: the scenario's)
  --out DIR         output directory (default runs/<scenario name>)
  --start-delay S   seconds between the team being up and t = 0, for discovery (default 4)
  --team-wait S     the topology manager fixes t = 0 once every agent and the recorder are
                    up, or after S seconds at most (default 60; 0: at its own start)
  --no-live-faults  the fault injector takes no live commands (only the scenario's faults)
  --agents-per-process K
                    K agents (each its own node and namespace) per process; default auto:
                    one per process up to 4 agents per core, beyond that
                    ceil(N / (2 * cores)) per process (about two processes per core)
  --one-process-per-agent
                    the same as --agents-per-process 1 (what `ros2 run ... agent` does)
  --agents FIRST-LAST
                    start only these agents (the others run elsewhere, e.g. on another
                    host: scripts/multi_host.sh); the recorder still records all of them
  --telemetry-every K
                    each agent publishes its telemetry every K-th tick (default 1: every
                    tick; the metrics are then taken on the recorded ticks)

  --vehicle-node    simulate the vehicles in their own process (`vehicles` node) and
                    run the agents with -p vehicle:=topic: measurement and command over
                    /agent_<i>/vehicle/{state,command}; a vehicle outlives its agent
  --odometry POS VEL
                    with --vehicle-node: state indices of position and velocity (comma
                    lists, e.g. 0,2 1,3), published as nav_msgs/Odometry per vehicle
  --restart         start the topology manager, the fault injector or the reference
                    again if it dies (up to 3 times each): the run keeps its time origin,
                    mode path and fault state; with --vehicle-node also a dead agent
                    process, which rejoins from its vehicle's measurements (without it
                    agents are not restarted: one would re-simulate its vehicle from 0)
  --restart-timeout S
                    a restarted process that has logged nothing at INFO or above S
                    seconds after its start (default 20) is taken as hung, killed and
                    started again (counted as a restart)

A process that dies during the run (other than the recorder) is reported and the run goes
on without it (logs/deaths.txt). Exit status: 0, 1 if the recorder failed, 2 for bad
arguments, 3 if the run completed but a process died and was not restarted.

Environment: ROS_DOMAIN_ID (default 0), ROS_AUTOMATIC_DISCOVERY_RANGE (default LOCALHOST).
TXT
}

REPO=$(cd -P -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd)
scenario="$REPO/params/default.yaml"
duration=""
out=""
start_delay=4
team_wait=60
live_faults=true
per_process=auto
telemetry_every=1
agents=""
restart=false
restart_timeout=20
vehicle_node=false
odometry=()
while [ "$#" -gt 0 ]; do
    case "$1" in
        --scenario) scenario=${2:?--scenario needs a file}; shift 2 ;;
        --duration) duration=${2:?--duration needs seconds}; shift 2 ;;
        --out) out=${2:?--out needs a directory}; shift 2 ;;
        --start-delay) start_delay=${2:?--start-delay needs seconds}; shift 2 ;;
        --team-wait) team_wait=${2:?--team-wait needs seconds}; shift 2 ;;
        --no-live-faults) live_faults=false; shift ;;
        --agents-per-process) per_process=${2:?--agents-per-process needs a number}; shift 2 ;;
        --one-process-per-agent) per_process=1; shift ;;
        --telemetry-every) telemetry_every=${2:?--telemetry-every needs a number}; shift 2 ;;
        --agents) agents=${2:?--agents needs FIRST-LAST}; shift 2 ;;
        --restart) restart=true; shift ;;
        --restart-timeout) restart_timeout=${2:?--restart-timeout needs seconds}; shift 2 ;;
        --vehicle-node) vehicle_node=true; shift ;;
        --odometry) odometry=(-p "odometry_position:=[${2:?--odometry needs POS VEL}]"
                              -p "odometry_velocity:=[${3:?--odometry needs POS VEL}]")
                    shift 3 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "run_formation.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
    esac
done
[ -f "$scenario" ] || { echo "run_formation.sh: $scenario: file not found" >&2; exit 2; }
[[ $restart_timeout =~ ^[1-9][0-9]*$ ]] || {
    echo "run_formation.sh: --restart-timeout: expected whole seconds >= 1, got" \
         "'$restart_timeout'" >&2; exit 2; }
scenario=$(cd -P -- "$(dirname -- "$scenario")" && pwd)/$(basename -- "$scenario")

# shellcheck source=scripts/ros_env.sh
. "$REPO/scripts/ros_env.sh"
ft_setup
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}

# The scenario is validated once here: a bad file stops the run before any node starts.
info=$( ft_exec ft-formation info "$scenario" ${duration:+--duration "$duration"} ) || exit 2
read -r name n_agents run_s <<<"$info"
if [ "$per_process" = auto ]; then
    cores=$(nproc 2>/dev/null || echo 2)
    if [ "$n_agents" -le $(( 4 * cores )) ]; then
        per_process=1
    else
        per_process=$(( (n_agents + 2 * cores - 1) / (2 * cores) ))
    fi
fi
first_agent=1
last_agent=$n_agents
if [ -n "$agents" ]; then
    first_agent=${agents%-*}
    last_agent=${agents#*-}
    case "$first_agent$last_agent" in
        ''|*[!0-9]*) echo "run_formation.sh: --agents needs FIRST-LAST, got $agents" >&2; exit 2 ;;
    esac
    if [ "$first_agent" -lt 1 ] || [ "$last_agent" -gt "$n_agents" ] \
            || [ "$first_agent" -gt "$last_agent" ]; then
        echo "run_formation.sh: --agents $agents: must lie in 1-$n_agents" >&2
        exit 2
    fi
fi
case "$per_process" in
    ''|*[!0-9]*|0) echo "run_formation.sh: --agents-per-process needs a number >= 1," \
                        "got $per_process" >&2; exit 2 ;;
esac
case "$team_wait" in
    ''|.|*[!0-9.]*|*.*.*) echo "run_formation.sh: --team-wait needs seconds >= 0," \
                               "got $team_wait" >&2; exit 2 ;;
esac
out=${out:-$REPO/runs/$name}
mkdir -p "$out/logs"
rm -rf "$out/bag" "$out/logs/fault_state.json" "$out/logs/origin.json"
: >"$out/logs/pids.txt"
out=$(cd -P -- "$out" && pwd)

pids=()
names=()
cleanup() {
    local pid
    trap - EXIT INT TERM
    for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
    for _ in $(seq 50); do
        local alive=0
        for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
        [ "$alive" -eq 0 ] && break
        sleep 0.1
    done
    for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
    sleep 0.5
    for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
    wait 2>/dev/null || true
}
trap cleanup EXIT
trap 'echo "interrupted"; exit 130' INT
trap 'exit 143' TERM

common=(-p "scenario:=$scenario")
[ -n "$duration" ] && common+=(-p "duration:=$duration")
agent_args=(-p "telemetry_every:=$telemetry_every")
$vehicle_node && agent_args+=(-p vehicle:=topic)

cmds=()
start() {  # start LOGNAME EXE ARGS... : one process, logged, its pid and command kept
    local log=$1
    shift
    ( ft_exec "$@" ) >"$out/logs/$log.log" 2>&1 &
    pids+=("$!")
    names+=("$log")
    cmds+=("$(printf '%q ' "$@")")
    echo "$log $!" >>"$out/logs/pids.txt"
}
restarts=()
awaiting=()       # k -> "START_S LOG_LINES" of a restarted process not yet heard from
restart_process() {  # restart_process K : the same command again, its log appended
    local k=$1
    local log="$out/logs/${names[$k]}.log"
    awaiting[$k]="$(date +%s) $(wc -l <"$log")"
    eval "set -- ${cmds[$k]}"
    ( ft_exec "$@" ) >>"$log" 2>&1 &
    pids[$k]=$!
    restarts[$k]=$(( ${restarts[$k]:-0} + 1 ))
    echo "${names[$k]} $!" >>"$out/logs/pids.txt"
}
# A process started after a kill -9 can hang in start-up (once seen: an agent that never
# logged a line; Fast DDS's shared-memory port mutex left locked by the killed process is
# the lead, docs/topics.md). Every node logs at INFO once its node exists; one that has
# not after restart_timeout s is killed, and the loop below starts it again.
check_restarted() {  # check_restarted K : clear, or kill a hung restarted process
    local k=$1 since lines
    read -r since lines <<<"${awaiting[$k]}"
    # One awk, no pipe: with pipefail, grep -q leaving early would fail the pipeline.
    if awk -v from=$((lines + 1)) 'NR >= from && /(INFO|WARN|ERROR)/ { found = 1; exit }
                                   END { exit !found }' "$out/logs/${names[$k]}.log"; then
        unset "awaiting[$k]"
    elif [ $(( $(date +%s) - since )) -ge "$restart_timeout" ]; then
        unset "awaiting[$k]"
        echo "warning: ${names[$k]} logged nothing ${restart_timeout} s after its restart;" \
             "taken as hung and killed" >&2
        echo "${names[$k]} hung after restart, killed" >>"$out/logs/deaths.txt"
        kill -9 "${pids[$k]}" 2>/dev/null || true
    fi
}

echo "run $name: $n_agents agents ($per_process per process), ${run_s} s," \
     "domain $ROS_DOMAIN_ID, output $out"
start recorder recorder --ros-args "${common[@]}" -p "out_dir:=$out"
# The injector keeps its state on disk and the manager its origin: either,
# started again, goes on with the same faults, clock and mode path (issue 13, item 8).
start fault_injector fault_injector --ros-args "${common[@]}" -p live_commands:=$live_faults \
    -p "state_file:=$out/logs/fault_state.json"
start reference reference --ros-args "${common[@]}"
if $vehicle_node; then
    ids=$(seq -s, "$first_agent" "$last_agent")
    start vehicles vehicles --ros-args "${common[@]}" -p "agent_ids:=[$ids]" \
        ${odometry[@]+"${odometry[@]}"}
fi
if [ "$per_process" -eq 1 ]; then
    for i in $(seq "$first_agent" "$last_agent"); do
        start "agent_$i" agent --ros-args -r "__ns:=/agent_$i" -p "agent_id:=$i" \
            "${common[@]}" "${agent_args[@]}"
    done
else
    # Several agents per process: each still its own node in /agent_<i> (no __ns remap).
    for first in $(seq "$first_agent" "$per_process" "$last_agent"); do
        last=$(( first + per_process - 1 ))
        [ "$last" -gt "$last_agent" ] && last=$last_agent
        ids=$(seq -s, "$first" "$last")
        start "agents_${first}-${last}" agent --ros-args -p "agent_ids:=[$ids]" \
            "${common[@]}" "${agent_args[@]}"
    done
fi
# The clock master fixes t = 0 start_delay s after the team is up (every agent's
# output and the recorder, at most team_wait s): starting ten processes can take longer
# than any fixed delay on a loaded machine.
wait_for=/recorder
$vehicle_node && wait_for+=,/vehicles
start topology_manager topology_manager --ros-args "${common[@]}" \
    -p "start_delay:=$start_delay" -p "origin_file:=$out/logs/origin.json" \
    -p "team_wait:=$team_wait" -p "wait_for:=$wait_for"
echo "started ${#pids[@]} processes: ${names[*]}"

# The recorder ends the run: it stops by itself after the scenario's duration, once the
# bag is closed and the summary written.
began=$(date +%s)
total=$(awk -v a="$run_s" -v b="$start_delay" 'BEGIN { printf "%d", a + b + 1 }')
last=0
# A process other than the recorder that dies does not end the run (issue 13, item 8):
# the others go on (agents keep their clock, the last mode and fault state they heard),
# the death is said once, with its exit status, and listed in logs/deaths.txt.
dead=()
: >"$out/logs/deaths.txt"
while kill -0 "${pids[0]}" 2>/dev/null; do
    for k in "${!pids[@]}"; do
        [ "$k" -eq 0 ] && continue
        case " ${dead[*]-} " in *" $k "*) continue ;; esac
        [ -n "${awaiting[$k]+x}" ] && check_restarted "$k"
        kill -0 "${pids[$k]}" 2>/dev/null && continue
        rc=0
        wait "${pids[$k]}" 2>/dev/null || rc=$?
        how="exit $rc"
        [ "$rc" -gt 128 ] && how="signal $((rc - 128))"
        restartable=true
        [[ ${names[$k]} == agent* ]] && ! $vehicle_node && restartable=false
        [ "${names[$k]}" = vehicles ] && restartable=false
        if $restart && $restartable && [ "${restarts[$k]:-0}" -lt 3 ]; then
            restart_process "$k"
            echo "warning: ${names[$k]} died ($how) at ~$(( $(date +%s) - began )) s;" \
                 "started again (restart ${restarts[$k]})" >&2
            echo "${names[$k]} $how restarted" >>"$out/logs/deaths.txt"
            continue
        fi
        dead+=("$k")
        echo "warning: ${names[$k]} died ($how) at ~$(( $(date +%s) - began )) s; the" \
             "run goes on without it; last lines of its log:" >&2
        tail -n 5 "$out/logs/${names[$k]}.log" >&2
        echo "${names[$k]} $how" >>"$out/logs/deaths.txt"
    done
    now=$(( $(date +%s) - began ))
    if [ $((now - last)) -ge 5 ]; then
        last=$now
        echo "  ${now} s / ~${total} s"
    fi
    sleep 0.5
done
status=0
wait "${pids[0]}" || status=$?
if [ "$status" -ne 0 ] || [ ! -f "$out/summary.json" ]; then
    echo "error: the recorder failed (exit $status); see $out/logs/recorder.log" >&2
    tail -n 5 "$out/logs/recorder.log" >&2
    exit 1
fi
( ft_exec ft-formation show "$out/summary.json" )
echo "bag: $out/bag   summary: $out/summary.json   plot: $out/formation.png"
if [ "${#dead[@]}" -gt 0 ]; then
    gone=()
    for k in "${dead[@]}"; do gone+=("${names[$k]}"); done
    echo "error: ${#dead[@]} process(es) died during the run and were not restarted:" \
         "${gone[*]} (logs/deaths.txt)" >&2
    exit 3
fi
