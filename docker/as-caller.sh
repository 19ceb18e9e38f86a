#!/bin/sh
# The entry point of the compose services: run a command as the caller, not
# as root, and (--rt) with exactly the two capabilities a real-time node uses:
# CAP_SYS_NICE (SCHED_FIFO) and CAP_IPC_LOCK (mlockall). Docker hands the
# capabilities of `cap_add` to a container's root only: one started as
# another user (`user: 1000`) has none, so the nodes could not raise their
# priority (RLIMIT_RTPRIO and RLIMIT_MEMLOCK cannot be raised either where
# the daemon has no CAP_SYS_RESOURCE). So the container starts as root and
# this script drops to the caller at once, keeping the two as ambient
# capabilities (setpriv, util-linux); every other capability is dropped from
# the bounding set too. docs/decisions/0006-realtime-budgets.md.
#
#   as-caller [--rt] COMMAND [ARGS...]
#
# The caller: WAVEBED_UID:WAVEBED_GID where set (docker/run.sh sets them),
# else the owner of /secrets (the node's secrets, mode 700: only their owner
# can read them), else of /wavebed/results. Started as another user than root, or
# with the two capabilities not granted (no cap_add), it runs the command as
# it is: a node then prints its one "not permitted" line and runs on.
set -eu
rt=""
if [ "${1:-}" = "--rt" ]; then rt=1; shift; fi
[ $# -gt 0 ] || { echo "as-caller: no command" >&2; exit 2; }
[ "$(id -u)" = 0 ] || exec "$@"

owner() { stat -c "$1" /secrets 2>/dev/null || stat -c "$1" /wavebed/results 2>/dev/null || echo 0; }
uid="${WAVEBED_UID:-$(owner %u)}"
gid="${WAVEBED_GID:-$(owner %g)}"
[ "$uid" = 0 ] && exec "$@"  # the caller is root: as before, root in the container

ids="--reuid=$uid --regid=$gid --clear-groups"
caps="-all,+sys_nice,+ipc_lock"
# shellcheck disable=SC2086  # $ids is three options
if [ -n "$rt" ] && setpriv $ids --inh-caps=$caps --ambient-caps=$caps --bounding-set=$caps \
    -- true 2>/dev/null; then
    exec setpriv $ids --inh-caps=$caps --ambient-caps=$caps --bounding-set=$caps -- "$@"
fi
exec setpriv $ids --inh-caps=-all --bounding-set=-all -- "$@"
