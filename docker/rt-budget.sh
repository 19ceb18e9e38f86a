#!/usr/bin/env bash
# The real-time budget of each node of a compose run: prints "ROBOT CONTROLLER
# NETEM", µs of SCHED_FIFO time per WAVEBED_RT_PERIOD_US (default 20000) each,
# for compose.yaml's WAVEBED_RT_ROBOT_US, WAVEBED_RT_CONTROLLER_US and
# WAVEBED_RT_NETEM_US; docker/run.sh calls it (docs/decisions/0006-realtime-budgets.md).
#
#   rt-budget.sh             the shares of what the machine has left
#   rt-budget.sh PROXY_US    the shares that go with a proxy already given PROXY_US
#   rt-budget.sh --fill      only give Docker's cgroup its share (below), print nothing:
#                            for budgets of your own (run.sh)
#   rt-budget.sh --env       the shares as compose's variables, for plain compose:
#                            env $(docker/rt-budget.sh --env) docker-compose -f docker/compose.yaml up
#
# Where the kernel rations SCHED_FIFO time by cgroup (cgroup v1 with
# CONFIG_RT_GROUP_SCHED), a container gets none unless its cgroup has a
# budget, and Docker's own cgroup (the daemon's --cpu-rt-runtime) has 0 by
# default: SCHED_FIFO then fails even with CAP_SYS_NICE. This gives Docker's
# cgroup what the machine's root group allows (if it has 0 and we may write
# it: root), then shares what no running container holds 5 : 4 : 5 between
# robot, controller and proxy, by what each loop needs (measured in the
# containers with the Rerun collector on, docs/decisions/0006-realtime-budgets.md: the
# robot's tick loop 27-29 % of a core with its 50 µs spin, the controller's 22 %, the proxy's
# 27-31 %; a budget binds per CPU, and a loop is one thread on one CPU; the
# nodes' other threads run at normal priority, --rt-scope loop). The 20 ms
# period: a node that overruns its share is held back for less than 20 ms,
# below the playout margin, not for up to a second (the default 1 s period);
# 10 ms gave more overruns (bursts of a few ticks' work over the share).
# Prints "0 0 0" where nothing is rationed (cgroup v2) or too little is left.
#
#   DOCKER_CPU_CGROUP   Docker's cpu cgroup (default /sys/fs/cgroup/cpu/docker)
set -euo pipefail
parent="${DOCKER_CPU_CGROUP:-/sys/fs/cgroup/cpu/docker}"
period="${WAVEBED_RT_PERIOD_US:-20000}"
weights=(5 4 5)  # robot, controller, netem
sum=$((weights[0] + weights[1] + weights[2]))
fill_only=0 as_env=0
[[ "${1:-}" == "--fill" ]] && fill_only=1 && shift
[[ "${1:-}" == "--env" ]] && as_env=1 && shift
say() {  # the three shares, as run.sh reads them or (--env) as compose's variables
    if ((as_env)); then
        echo "WAVEBED_RT_ROBOT_US=$1 WAVEBED_RT_CONTROLLER_US=$2 WAVEBED_RT_NETEM_US=$3"
    else
        echo "$1 $2 $3"
    fi
}
if [[ $# -gt 0 ]]; then  # the proxy's share is given: the others in proportion
    say "$(($1 * weights[0] / weights[2]))" "$(($1 * weights[1] / weights[2]))" "$1"
    exit 0
fi
used=0
log() { echo "rt-budget: $*" >&2; }
if [[ ! -f "$parent/cpu.rt_runtime_us" ]]; then
    ((fill_only)) || say 0 0 0  # no real-time group scheduling here: nothing to ration (cgroup v2, or not built in)
    exit 0
fi
root="$(dirname "$parent")"
total="$(cat "$parent/cpu.rt_runtime_us")"
if [[ "$total" == 0 && -w "$parent/cpu.rt_runtime_us" ]]; then
    total="$(cat "$root/cpu.rt_runtime_us")"
    for child in "$root"/*/cpu.rt_runtime_us; do
        [[ "$child" == "$parent/cpu.rt_runtime_us" ]] || used=$((used + $(cat "$child")))
    done
    total=$((total - used)) && used=0
    if echo "$total" >"$parent/cpu.rt_runtime_us" 2>/dev/null; then
        log "gave Docker's cgroup a real-time budget of $total µs/s (it had 0; = dockerd --cpu-rt-runtime=$total)"
    else
        total=0
    fi
fi
((fill_only)) && exit 0
for child in "$parent"/*/; do  # what the running containers hold, per second
    [[ -f "$child/cpu.rt_runtime_us" ]] || continue
    share="$(cat "$child/cpu.rt_runtime_us")"
    ((share > 0)) && used=$((used + share * 1000000 / $(cat "$child/cpu.rt_period_us")))
done
total=$((total * 1000000 / $(cat "$parent/cpu.rt_period_us")))
left=$(((total - used) * period / 1000000))  # µs per period, for the three nodes
shares=()
for w in "${weights[@]}"; do shares+=($((left * w / sum))); done
if ((shares[2] * 10 < period)); then  # the proxy under 10 %: not enough for a run
    log "no real-time budget for the containers ($parent: $total µs/s, $used µs/s held): the nodes run at normal priority"
    shares=(0 0 0)
else
    log "real-time budget per $period µs: robot ${shares[0]}, controller ${shares[1]}, netem ${shares[2]} µs of SCHED_FIFO"
fi
say "${shares[@]}"
