# wavebed in three containers: robot, controller and the netem proxy, which
# is the only Zenoh node on both networks (robot and controller cannot reach
# each other). Zenoh peers with explicit endpoints over mutual TLS, with
# user/password authentication and access control (docker/make-secrets.sh).
# A fourth container, `rerun`, collects the nodes' Rerun logs into one
# recording and serves it to a viewer, live, on a random localhost port
# (`docker-compose -f docker/compose.yaml port rerun 9876`); it stops by itself
# once every node has ended (or none started within 30 s: one was refused).
#
# Results (docs/guide/results.md "Result folders"): nothing is deleted. docker/run.sh gives each run
# a new folder, $RESULTS_DIR/$SCENARIO/<UTC time>-docker (RUN_FOLDER), with the
# recording in it (run.rrd). Plain compose passes no --out: the three nodes
# write into their session's own folder, $RESULTS_DIR/$SCENARIO/<UTC
# time>-<session>, the recording beside it ($RESULTS_DIR/$SCENARIO/rerun-<UTC
# time>.rrd); WAVEBED_OUT (a folder under results/, as the containers see it)
# gives them one instead.
#
#   docker/run.sh                                   # = the lines below, plus exit codes
#   SCENARIO=paper_fig8 WAVEBED_ARGS="--set t_end=5" docker/run.sh
#   docker-compose -f docker/compose.yaml up        # or: docker compose -f ... up
#       (after docker/make-secrets.sh, or after docker/run.sh, which makes the
#       secrets; it ends when the nodes and then the collector have ended)
#
# Real time (docs/decisions/0006-realtime-budgets.md): every container starts as root and
# docker/as-caller.sh drops it at once to the caller (WAVEBED_UID:WAVEBED_GID,
# else the owner of the mounted secrets), the nodes keeping only CAP_SYS_NICE and
# CAP_IPC_LOCK (SCHED_FIFO and mlockall; Docker gives cap_add to root only).
# Where the kernel groups real-time CPU time by cgroup (cgroup v1 with
# CONFIG_RT_GROUP_SCHED: /sys/fs/cgroup/cpu/docker/cpu.rt_runtime_us exists) a
# container gets SCHED_FIFO only with a real-time budget of its own,
# WAVEBED_RT_ROBOT_US, WAVEBED_RT_CONTROLLER_US and WAVEBED_RT_NETEM_US µs in
# every WAVEBED_RT_PERIOD_US (20 ms): docker/run.sh sets them, 5 : 4 : 5 of what
# is left (docker/rt-budget.sh; WAVEBED_RT_RUNTIME_US: one value for all three
# instead, or all three of WAVEBED_RT_ROBOT_US, WAVEBED_RT_CONTROLLER_US and
# WAVEBED_RT_NETEM_US given: yours, per node; and the Docker daemon's share,
# if that is 0: the `dockerd --cpu-rt-runtime` of the running daemon); without
# it (0: plain compose's default, as Docker refuses any other value where the
# kernel has no such budget or Docker's own group has none left) the nodes run
# at normal priority and say so in one line, naming what they need. Only
# the nodes' loops draw on it (--rt-scope loop: their other threads at normal
# priority, wavebed/split/realtime/scheduling.py), and they sleep up to each tick instead
# of spinning its last 50 µs (--spin 0): a spinning FIFO thread spends its budget
# waiting, and a side over its budget stalls for the rest of the period
# (docs/decisions/0006-realtime-budgets.md; WAVEBED_ARGS="--spin 5e-5" spins again: the options
# there come last). The Rerun collector runs at SCHED_IDLE with the smallest CPU weight: it takes
# only what the nodes leave.
#
# Variables: SCENARIO (a scenarios/*.toml name, default paper_fig9), MODE
# (realtime by default, or virtual), WAVEBED_ARGS (more options for all three
# nodes, e.g. "--set t_end=5"), RERUN (the nodes' --rerun, default
# connect=rerun+http://rerun:9876/proxy; off: no recording), RESULTS_DIR
# (results land in folders under $RESULTS_DIR/$SCENARIO, default ../results;
# WAVEBED_OUT and RERUN_FILE above: the nodes' folder and the recording's file
# under it, as the containers see them; run.sh sets both from RUN_FOLDER), SCENARIOS_DIR
# (default ../scenarios), SECRETS_DIR (default ./secrets, from make-secrets.sh),
# WAVEBED_UID/WAVEBED_GID (who runs the containers and owns the results;
# run.sh passes yours; unset: the owner of the secrets), WAVEBED_IMAGE (the
# image of every service, default wavebed:latest, as docker/build.sh tags it;
# IMAGE=... docker/build.sh builds another tag), WAVEBED_RT_ROBOT_US,
# WAVEBED_RT_CONTROLLER_US, WAVEBED_RT_NETEM_US (run.sh: yours if you give all
# three, else from WAVEBED_RT_RUNTIME_US or rt-budget.sh) and WAVEBED_RT_PERIOD_US
# (above; default 0: no real-time budget),
# COMPOSE_PROJECT_NAME (run.sh: wavebed).
# Written in the compose file format 3.8, which docker-compose 1.29 and
# `docker compose` both accept.
version: "3.8"

x-caller: &caller
  WAVEBED_UID: ${WAVEBED_UID:-}
  WAVEBED_GID: ${WAVEBED_GID:-}
  WAVEBED_OUT: ${WAVEBED_OUT:-}  # the nodes' --out (run.sh's folder); empty: their session's

x-node: &node
  image: ${WAVEBED_IMAGE:-wavebed:latest}
  user: "0:0"  # only until as-caller drops to the caller
  entrypoint: ["as-caller", "--rt", "wavebed"]
  environment: *caller
  init: true
  cap_add: [SYS_NICE, IPC_LOCK]  # real time: SCHED_FIFO and mlockall (wavebed/split/realtime/scheduling.py)
  cpu_rt_period: ${WAVEBED_RT_PERIOD_US:-20000}us  # a node over its budget stalls < 20 ms, below the margin
  stop_grace_period: 30s  # time to write the results and merge, even on a busy host
  depends_on: [rerun]

services:
  rerun:
    image: ${WAVEBED_IMAGE:-wavebed:latest}
    user: "0:0"  # only until as-caller drops to the caller (no capabilities)
    entrypoint: ["as-caller", "rerun-collector"]
    environment:
      <<: *caller
      WAVEBED_NODES: robot controller netem  # it ends once these have ended
    init: true
    cpu_shares: 2  # the smallest CPU weight: the nodes first (it runs at SCHED_IDLE too)
    stop_grace_period: 2m  # stopped, it compacts the recording (rerun-collector.sh)
    # a file of its own: RERUN_FILE (run.sh: <its folder>/run.rrd), else rerun-<UTC time>.rrd
    command: ["/wavebed/results/${SCENARIO:-paper_fig9}/${RERUN_FILE:-}"]
    volumes:
      - ${RESULTS_DIR:-../results}:/wavebed/results
    # on both node networks, but it relays nothing to them: robot and
    # controller still cannot reach each other
    networks: [robot_net, controller_net, viewer_net]
    ports: ["127.0.0.1::9876"]

  netem:
    <<: *node
    cpu_rt_runtime: ${WAVEBED_RT_NETEM_US:-0}us  # µs of SCHED_FIFO per period (cgroup v1)
    command: >-
      netem scenarios/${SCENARIO:-paper_fig9}.toml --run ${SCENARIO:-paper_fig9}
      --mode ${MODE:-realtime} --listen tls/0.0.0.0:7447 --zenoh-config /secrets/zenoh.json5 --key-file /secrets/run.key
      --rerun ${RERUN:-connect=rerun+http://rerun:9876/proxy} --rt-scope loop --spin 0 ${WAVEBED_ARGS:-}
    volumes:
      - ${RESULTS_DIR:-../results}:/wavebed/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
      - ${SECRETS_DIR:-./secrets}/netem:/secrets:ro
    networks: [robot_net, controller_net]

  robot:
    <<: *node
    cpu_rt_runtime: ${WAVEBED_RT_ROBOT_US:-0}us  # µs of SCHED_FIFO per period (cgroup v1)
    command: >-
      robot scenarios/${SCENARIO:-paper_fig9}.toml --run ${SCENARIO:-paper_fig9}
      --mode ${MODE:-realtime} --connect tls/netem:7447 --zenoh-config /secrets/zenoh.json5 --key-file /secrets/run.key
      --rerun ${RERUN:-connect=rerun+http://rerun:9876/proxy} --rt-scope loop --spin 0 ${WAVEBED_ARGS:-}
    volumes:
      - ${RESULTS_DIR:-../results}:/wavebed/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
      - ${SECRETS_DIR:-./secrets}/robot:/secrets:ro
    networks: [robot_net]

  controller:
    <<: *node
    cpu_rt_runtime: ${WAVEBED_RT_CONTROLLER_US:-0}us  # µs of SCHED_FIFO per period (cgroup v1)
    command: >-
      controller scenarios/${SCENARIO:-paper_fig9}.toml --run ${SCENARIO:-paper_fig9}
      --mode ${MODE:-realtime} --connect tls/netem:7447 --zenoh-config /secrets/zenoh.json5 --key-file /secrets/run.key
      --rerun ${RERUN:-connect=rerun+http://rerun:9876/proxy} --rt-scope loop --spin 0 ${WAVEBED_ARGS:-}
    volumes:
      - ${RESULTS_DIR:-../results}:/wavebed/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
      - ${SECRETS_DIR:-./secrets}/controller:/secrets:ro
    networks: [controller_net]

networks:
  robot_net:
    internal: true  # no route out of the project, none between the two networks
  controller_net:
    internal: true
  viewer_net: {}  # the collector's port to the host (localhost only)
