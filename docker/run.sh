#!/usr/bin/env bash
# Run a scenario in three containers (docker/compose.yaml) and exit with a
# code that tells success from failure:
#
#   docker/run.sh                                      # SCENARIO=paper_fig9, real time
#   SCENARIO=paper_fig8 WAVEBED_ARGS="--set t_end=5" docker/run.sh
#   MODE=virtual SCENARIO=paper_fig6 docker/run.sh     # deterministic, as fast as it goes
#   BLOCKS_DIR=examples SCENARIOS_DIR=mine SCENARIO=pd docker/run.sh  # your own blocks
#
# Each run's results land in a new folder, $RESULTS_DIR/$SCENARIO/$RUN_FOLDER
# (default results/<scenario>/<UTC time>-docker; results/<scenario>/latest
# links to the newest complete one), owned by you: the containers run with your
# user and group id. Nothing is deleted: a RUN_FOLDER that holds a result is
# refused (exit 2) unless WAVEBED_ARGS has --force (the nodes then replace it).
# It makes the secrets (docker/make-secrets.sh) and the image (docker/build.sh)
# if they are missing, starts the compose
# project and shows the nodes' output until they end (Ctrl-C stops them: every
# node writes what it has, and the process that completes the session merges), stops the
# Rerun collector (run.rrd), removes the containers and networks, and exits with
#   0    every node finished and summary.json was written,
#   130  interrupted (partial results are still merged),
#   else the first failing node's exit code (1: a peer timed out, 2: a bad
#        scenario), or 1 when no summary came out.
# BLOCKS_DIR (a package folder of your own blocks, docs/guide/writing-a-block.md) adds
# docker/compose.blocks.yaml: mounted into the nodes as a package of the
# folder's name, on their PYTHONPATH.
# Extra arguments go to `docker-compose up --detach`.
set -euo pipefail

HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(dirname "$HERE")"
export SCENARIO="${SCENARIO:-paper_fig9}"
export RESULTS_DIR="${RESULTS_DIR:-$ROOT/results}"
RESULTS_DIR="$(mkdir -p "$RESULTS_DIR" && cd "$RESULTS_DIR" && pwd)"
export WAVEBED_UID="${WAVEBED_UID:-$(id -u)}" WAVEBED_GID="${WAVEBED_GID:-$(id -g)}"
export WAVEBED_IMAGE="${WAVEBED_IMAGE:-wavebed:latest}"
export SECRETS_DIR="$(realpath -m "${SECRETS_DIR:-$HERE/secrets}")"
export COMPOSE_PROJECT_NAME="${COMPOSE_PROJECT_NAME:-wavebed}"
log() { echo "run: $*" >&2; }

if docker compose version >/dev/null 2>&1; then
    COMPOSE=(docker compose)
else
    COMPOSE=(docker-compose)
fi
COMPOSE+=(-f "$HERE/compose.yaml")
if [[ -n "${BLOCKS_DIR:-}" ]]; then
    if [[ ! -d "$BLOCKS_DIR" ]]; then
        log "BLOCKS_DIR: no folder $BLOCKS_DIR"
        exit 2
    fi
    BLOCKS_DIR="$(cd "$BLOCKS_DIR" && pwd)"
    export BLOCKS_DIR BLOCKS_PACKAGE="${BLOCKS_PACKAGE:-$(basename "$BLOCKS_DIR")}"
    COMPOSE+=(-f "$HERE/compose.blocks.yaml")
fi

# absolute: compose would read a relative one from docker/, not from where you are
export SCENARIOS_DIR="$(realpath -m "${SCENARIOS_DIR:-$ROOT/scenarios}")"
if [[ ! -f "$SCENARIOS_DIR/$SCENARIO.toml" ]]; then
    log "no scenario '$SCENARIO' in $SCENARIOS_DIR/"
    exit 2
fi
"$HERE/make-secrets.sh"
# each node's real-time budget, where cgroups ration it (docker/rt-budget.sh)
export WAVEBED_RT_PERIOD_US="${WAVEBED_RT_PERIOD_US:-20000}"
budgets=()
if [[ -n "${WAVEBED_RT_RUNTIME_US:-}" ]]; then  # yours, for every node
    budgets=("$WAVEBED_RT_RUNTIME_US" "$WAVEBED_RT_RUNTIME_US" "$WAVEBED_RT_RUNTIME_US")
elif [[ -n "${WAVEBED_RT_ROBOT_US:-}${WAVEBED_RT_CONTROLLER_US:-}${WAVEBED_RT_NETEM_US:-}" ]]; then
    for var in WAVEBED_RT_ROBOT_US WAVEBED_RT_CONTROLLER_US WAVEBED_RT_NETEM_US; do
        [[ "${!var:-}" =~ ^[0-9]+$ ]] || { log "$var: give all three node budgets, in µs (0: none)"; exit 2; }
    done  # yours, per node
    budgets=("$WAVEBED_RT_ROBOT_US" "$WAVEBED_RT_CONTROLLER_US" "$WAVEBED_RT_NETEM_US")
fi
if ((${#budgets[@]})); then  # Docker's cgroup must still have a share to hand out
    "$HERE/rt-budget.sh" --fill
    log "real-time budget per $WAVEBED_RT_PERIOD_US µs, yours: robot ${budgets[0]}, controller ${budgets[1]}, netem ${budgets[2]} µs"
else
    started="$("${COMPOSE[@]}" ps -q netem 2>/dev/null || true)"
    if [[ -n "$started" ]]; then  # a proxy started before (by hand): keep its budget, or
        # `up` would recreate it (a changed setting) and the stopped proxy's part would stay
        proxy="$(docker inspect -f '{{.HostConfig.CpuRealtimeRuntime}}' "$started")"
        read -r -a budgets < <("$HERE/rt-budget.sh" "$proxy")  # the sides' in proportion
    else
        read -r -a budgets < <("$HERE/rt-budget.sh")
    fi
fi
export WAVEBED_RT_ROBOT_US="${budgets[0]}" WAVEBED_RT_CONTROLLER_US="${budgets[1]}"
export WAVEBED_RT_NETEM_US="${budgets[2]}"
docker image inspect "$WAVEBED_IMAGE" >/dev/null 2>&1 || "$HERE/build.sh"

export RUN_FOLDER="${RUN_FOLDER:-$(date -u +%Y-%m-%dT%H-%M-%S)-docker}"
[[ "$RUN_FOLDER" =~ ^[A-Za-z0-9._-]+$ && "$RUN_FOLDER" != latest ]] || {
    log "RUN_FOLDER: a folder name (letters, digits, . _ -), got '$RUN_FOLDER'"
    exit 2
}
OUT="$RESULTS_DIR/$SCENARIO/$RUN_FOLDER"
export WAVEBED_OUT="results/$SCENARIO/$RUN_FOLDER"  # the nodes' --out, as they see it
export RERUN_FILE="$RUN_FOLDER/run.rrd"
force=0
[[ " ${WAVEBED_ARGS:-} " == *" --force "* ]] && force=1
held=()
for name in summary.json signals.npz figure.png robot.json controller.json netem.json run.rrd; do
    [[ -e "$OUT/$name" ]] && held+=("$name")
done
if ((${#held[@]})) && ((!force)); then  # the nodes would refuse it too (wavebed/split/results/out_folder.py)
    log "$OUT holds an earlier result (${held[*]}): give another RUN_FOLDER, or WAVEBED_ARGS=--force to replace it"
    exit 2
fi
if ((force)) && [[ -e "$OUT/run.rrd" ]]; then  # the collector's new one goes there
    rm -f "$OUT/run.rrd"
fi
mkdir -p "$OUT"  # by you, before Docker would make it as root

cleanup() { "${COMPOSE[@]}" down --remove-orphans --timeout 5 >/dev/null 2>&1 || true; }
trap cleanup EXIT
NODES=(robot controller netem)
ids=()
stop_asked=0
stop_nodes() {
    stop_asked=1
    ((${#ids[@]})) || return 0  # not started yet: stopped as soon as their ids are known
    log "stopping the nodes (they write what they have; the last to end merges)"
    docker stop --time 30 "${ids[@]}" >/dev/null 2>&1 || true
}
# from here on Ctrl-C stops the nodes gracefully (before, a Ctrl-C during the start,
# while the ids were looked up, killed this script and `down` killed the merging proxy)
trap stop_nodes INT TERM
# the compose tool itself never sees the terminal's Ctrl-C (this script's trap stops the
# nodes): docker-compose is a Python program, and a SIGINT while it imports is a traceback
compose() { (trap '' INT; exec "${COMPOSE[@]}" "$@"); }
log "$SCENARIO (${MODE:-realtime}) in $COMPOSE_PROJECT_NAME, results in $OUT"
compose up --detach --no-build --remove-orphans "$@" >&2 || stop_asked=1
compose logs --follow --no-color robot controller netem &
logs=$!
port="$(compose port rerun 9876 2>/dev/null || true)"
[[ -n "$port" ]] && log "watch it live: rerun --connect rerun+http://$port/proxy"

found=()
for service in "${NODES[@]}"; do found+=("$(compose ps -q "$service" || true)"); done
for id in "${found[@]}"; do [[ -n "$id" ]] && ids+=("$id"); done
((stop_asked)) && stop_nodes
# wait in the background: a trapped Ctrl-C interrupts `wait`, not `docker wait`
((${#ids[@]})) && docker wait "${ids[@]}" >/dev/null &
waiter=$!
while kill -0 "$waiter" 2>/dev/null; do wait "$waiter" || true; done
trap - INT TERM
# the nodes closed their Rerun streams before exiting: the collector stops by itself once
# they are gone (rerun-collector.sh) and compacts the file (~1 s for 12 s of run, more for
# long ones); a stop of ours on top of its own raced with that: wait for it, stop it only
# if it does not end
rerun_id="$(compose ps -q rerun 2>/dev/null || true)"
if [[ -n "$rerun_id" ]] && ! timeout 150 docker wait "$rerun_id" >/dev/null 2>&1; then
    compose stop --timeout 120 rerun >/dev/null 2>&1 || true
fi
kill "$logs" 2>/dev/null || true
wait "$logs" 2>/dev/null || true

code=0
for i in "${!NODES[@]}"; do
    c=1  # a node never created
    [[ -n "${found[$i]}" ]] && c="$(docker inspect -f '{{.State.ExitCode}}' "${found[$i]}" 2>/dev/null || echo 1)"
    if [[ "$c" != 0 ]]; then
        log "${NODES[$i]} exited with code $c"
        [[ "$code" == 0 ]] && code="$c"
    fi
done
if ((stop_asked)) && ((${#ids[@]} == 0)); then
    code=130  # stopped before any node was created
fi
if [[ ! -f "$OUT/summary.json" ]]; then
    log "no summary.json in $OUT"
    [[ "$code" == 0 ]] && code=1
fi
if [[ "$code" == 0 ]]; then
    ln -sfn "$RUN_FOLDER" "$RESULTS_DIR/$SCENARIO/.latest.$$" \
        && mv -Tf "$RESULTS_DIR/$SCENARIO/.latest.$$" "$RESULTS_DIR/$SCENARIO/latest"
    log "done: $OUT"
else
    log "failed ($code); what there is is in $OUT"
fi
exit "$code"
