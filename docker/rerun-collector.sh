#!/bin/sh
# The Rerun collector of a compose run (the `rerun` service): a gRPC server
# that the nodes connect to (--rerun connect=rerun+http://rerun:9876/proxy)
# and that saves everything they send, as one recording, to an .rrd. A viewer
# may connect to it too, live. Stopped (docker stop: SIGTERM), it ends the
# server and rewrites the file compacted, with its index footer (`rerun rrd
# optimize`: the server stores every small chunk the nodes' loggers sent, ~10 000
# for 12 s of paper_fig9, and a viewer opening that shows its views filling in
# for many seconds; compacted, ~180 chunks; the host's `--rerun save` has ~600).
# Above OPTIMIZE_MAX_BYTES (optimize holds the recording in memory) or if
# optimize fails, it only adds the footer (`rerun rrd migrate`).
# It never replaces a file: OUT ending in / (a folder) gets rerun-<UTC time>.rrd
# there, and an OUT that exists gets -2, -3 ... before .rrd. With WAVEBED_NODES
# (host names: compose's node services) it also stops by itself, as on SIGTERM,
# once every one of them has ended (Docker's DNS forgets a stopped container),
# or when none has started within NODES_START_S (a node refused at once), so
# plain `docker-compose up` ends with the nodes.
#
#   rerun-collector [OUT.rrd | FOLDER/] [more rerun options]   (default /wavebed/results/)
set -eu
out="${1:-/wavebed/results/}"
[ $# -gt 0 ] && shift
bin="$(python3 -c 'import os, rerun_cli; print(os.path.dirname(rerun_cli.__file__))')/rerun"
case "$out" in */) out="${out}rerun-$(date -u +%Y-%m-%dT%H-%M-%S).rrd" ;; esac
mkdir -p "$(dirname "$out")"
n=1
base="${out%.rrd}"
while [ -e "$out" ]; do n=$((n + 1)); out="$base-$n.rrd"; done
idle() {  # exec "$@" under SCHED_IDLE (a policy anyone may lower to), else nice 19
    # (called with &: the exec replaces that subshell, so $! is the server itself)
    exec python3 -c 'import os, sys
try:
    os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
except OSError:
    os.nice(19)
os.execv(sys.argv[1], sys.argv[1:])' "$@"
}
idle "$bin" --save "$out" --bind 0.0.0.0 --port 9876 "$@" &
pid=$!
OPTIMIZE_MAX_BYTES=$((2 * 1024 * 1024 * 1024))
compact() {  # the file compacted in place (a kill mid-way leaves the original)
    [ "$(stat -c %s "$out")" -le "$OPTIMIZE_MAX_BYTES" ] || return 1
    "$bin" rrd optimize "$out" -o "$out.optimized" >/dev/null 2>&1 \
        && mv -f "$out.optimized" "$out"
}
finishing="" watcher=""
finish() {
    [ -z "$finishing" ] || return 0  # a second stop (run.sh's, after the watch's) waits
    finishing=1
    [ -z "$watcher" ] || kill "$watcher" 2>/dev/null || true
    kill -TERM "$pid" 2>/dev/null || true
    # until it has ended: a second stop (the watch's, run.sh's) interrupts `wait`
    while kill -0 "$pid" 2>/dev/null; do wait "$pid" 2>/dev/null || true; done
    if [ -s "$out" ]; then
        if ! compact && "$bin" rrd migrate "$out" >/dev/null 2>&1; then
            rm -f "${out%.rrd}.backup.rrd"
        fi
        rm -f "$out.optimized"  # what a failed optimize left
    fi
    echo "rerun: saved $out"
    exit 0
}
NODES_START_S=30
watch_nodes() {  # SIGTERM to this script once the nodes are gone (or never came)
    seen="" waited=0 gone=0
    while sleep 1; do
        up=""
        for node in $WAVEBED_NODES; do
            getent hosts "$node" >/dev/null 2>&1 && up=1
        done
        waited=$((waited + 1))
        if [ -n "$up" ]; then seen=1 gone=0; else gone=$((gone + 1)); fi
        if { [ -n "$seen" ] && [ "$gone" -ge 2 ]; } || { [ -z "$seen" ] && [ "$waited" -ge "$NODES_START_S" ]; }; then
            echo "rerun: the nodes have ended: stopping"
            kill -TERM "$$"
            return 0
        fi
    done
}
watcher=""
trap finish TERM INT
if [ -n "${WAVEBED_NODES:-}" ]; then
    watch_nodes &
    watcher=$!
fi
wait "$pid"
