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
#
#   rerun-collector [OUT.rrd] [more rerun options]       (default /results/run.rrd)
set -eu
out="${1:-/results/run.rrd}"
[ $# -gt 0 ] && shift
bin="$(python3 -c 'import os, rerun_cli; print(os.path.dirname(rerun_cli.__file__))')/rerun"
mkdir -p "$(dirname "$out")"
rm -f "$out"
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
finish() {
    kill -TERM "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
    if [ -s "$out" ]; then
        if ! compact && "$bin" rrd migrate "$out" >/dev/null 2>&1; then
            rm -f "${out%.rrd}.backup.rrd"
        fi
        rm -f "$out.optimized"  # what a failed optimize left
    fi
    echo "rerun: saved $out"
    exit 0
}
trap finish TERM INT
wait "$pid"
