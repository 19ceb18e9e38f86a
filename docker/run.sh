#!/usr/bin/env bash
# Run a scenario in three containers (docker/compose.yaml) and exit with a
# code that tells success from failure:
#
#   docker/run.sh                                      # SCENARIO=paper_fig9, real time
#   SCENARIO=paper_fig8 WAVEBED_ARGS="--set t_end=5" docker/run.sh
#   MODE=virtual SCENARIO=paper_fig6 docker/run.sh     # deterministic, as fast as it goes
#
# Results land in $RESULTS_DIR/$SCENARIO (default results/<scenario>), owned by
# you: the containers run with your user and group id. It makes the secrets
# (docker/make-secrets.sh) and the image (docker/build.sh) if they are missing,
# clears the previous run's parts from the result folder, runs the compose
# project in the foreground (Ctrl-C stops it; every node writes what it has,
# and the side that ends last merges), removes the containers and networks, and
# exits with
#   0    every node finished and summary.json was written,
#   130  interrupted (partial results are still merged),
#   else the first failing node's exit code (1: a peer timed out, 2: a bad
#        scenario), or 1 when no summary came out.
# Extra arguments go to `up` (e.g. --quiet-pull is harmless, -d is not supported).
set -euo pipefail

HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(dirname "$HERE")"
export SCENARIO="${SCENARIO:-paper_fig9}"
export RESULTS_DIR="${RESULTS_DIR:-$ROOT/results}"
RESULTS_DIR="$(mkdir -p "$RESULTS_DIR" && cd "$RESULTS_DIR" && pwd)"
export WAVEBED_UID="${WAVEBED_UID:-$(id -u)}" WAVEBED_GID="${WAVEBED_GID:-$(id -g)}"
export WAVEBED_IMAGE="${WAVEBED_IMAGE:-wavebed:latest}"
export COMPOSE_PROJECT_NAME="${COMPOSE_PROJECT_NAME:-wavebed}"
log() { echo "run: $*" >&2; }

if docker compose version >/dev/null 2>&1; then
    COMPOSE=(docker compose)
else
    COMPOSE=(docker-compose)
fi
COMPOSE+=(-f "$HERE/compose.yaml")

if [[ ! -f "${SCENARIOS_DIR:-$ROOT/scenarios}/$SCENARIO.toml" ]]; then
    log "no scenario '$SCENARIO' in ${SCENARIOS_DIR:-$ROOT/scenarios}/"
    exit 2
fi
"$HERE/make-secrets.sh"
docker image inspect "$WAVEBED_IMAGE" >/dev/null 2>&1 || "$HERE/build.sh"

OUT="$RESULTS_DIR/$SCENARIO"
mkdir -p "$OUT"  # by you, before Docker would make it as root
for stale in robot.npz controller.npz robot.json controller.json netem.json \
    summary.json signals.npz figure.png; do
    rm -f "$OUT/$stale"
done

cleanup() { "${COMPOSE[@]}" down --remove-orphans >/dev/null 2>&1 || true; }
trap cleanup EXIT
trap '' INT  # Ctrl-C goes to compose, which stops the containers (SIGTERM)
log "$SCENARIO (${MODE:-realtime}) in $COMPOSE_PROJECT_NAME, results in $OUT"
"${COMPOSE[@]}" up --no-build --no-color --remove-orphans "$@" || true
trap - INT

code=0
for service in robot controller netem; do
    id="$("${COMPOSE[@]}" ps -q "$service" 2>/dev/null || true)"
    c="$(docker inspect -f '{{.State.ExitCode}}' "$id" 2>/dev/null || echo 1)"
    if [[ "$c" != 0 ]]; then
        log "$service exited with code $c"
        [[ "$code" == 0 ]] && code="$c"
    fi
done
if [[ ! -f "$OUT/summary.json" ]]; then
    log "no summary.json in $OUT"
    [[ "$code" == 0 ]] && code=1
fi
[[ "$code" == 0 ]] && log "done: $OUT" || log "failed ($code); what there is is in $OUT"
exit "$code"
