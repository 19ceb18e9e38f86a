# wavebed in three containers: robot, controller and the netem proxy, which
# is the only Zenoh node on both networks (robot and controller cannot reach
# each other). Zenoh peers with explicit endpoints over mutual TLS, with
# user/password authentication and access control (docker/make-secrets.sh).
# A fourth container, `rerun`, collects the nodes' Rerun logs into one
# recording, $RESULTS_DIR/$SCENARIO/run.rrd, and serves it to a viewer, live,
# on a random localhost port (`docker-compose -f docker/compose.yaml port rerun 9876`).
#
#   docker/run.sh                                   # = the lines below, plus exit codes
#   SCENARIO=paper_fig8 WAVEBED_ARGS="--set t_end=5" docker/run.sh
#   docker-compose -f docker/compose.yaml up        # or: docker compose -f ... up
#       (after docker/make-secrets.sh, which also writes docker/.env with your
#       user and group id; Ctrl-C once the nodes are done: the collector stays up)
#
# Variables: SCENARIO (a scenarios/*.toml name, default paper_fig9), MODE
# (realtime by default, or virtual), WAVEBED_ARGS (more options for all three
# nodes, e.g. "--set t_end=5"), RERUN (the nodes' --rerun, default
# connect=rerun+http://rerun:9876/proxy; off: no recording), RESULTS_DIR
# (results land in $RESULTS_DIR/$SCENARIO, default ../results), SCENARIOS_DIR
# (default ../scenarios), SECRETS_DIR (default ./secrets, from make-secrets.sh),
# WAVEBED_UID/WAVEBED_GID (who owns the results; run.sh passes yours),
# WAVEBED_IMAGE (default wavebed:latest, from docker/build.sh).
# Written in the compose file format 3.8, which docker-compose 1.29 and
# `docker compose` both accept.
version: "3.8"

x-node: &node
  image: ${WAVEBED_IMAGE:-wavebed:latest}
  user: "${WAVEBED_UID:-1000}:${WAVEBED_GID:-1000}"
  init: true
  cap_add: [SYS_NICE]  # real time: the nodes raise their priority
  stop_grace_period: 30s  # time to write the results and merge, even on a busy host
  depends_on: [rerun]

services:
  rerun:
    image: ${WAVEBED_IMAGE:-wavebed:latest}
    user: "${WAVEBED_UID:-1000}:${WAVEBED_GID:-1000}"
    init: true
    entrypoint: ["rerun-collector"]
    command: ["/results/${SCENARIO:-paper_fig9}/run.rrd"]
    volumes:
      - ${RESULTS_DIR:-../results}:/results
    # on both node networks, but it relays nothing to them: robot and
    # controller still cannot reach each other
    networks: [robot_net, controller_net, viewer_net]
    ports: ["127.0.0.1::9876"]

  netem:
    <<: *node
    command: >-
      netem scenarios/${SCENARIO:-paper_fig9}.toml --run ${SCENARIO:-paper_fig9} --out /results/${SCENARIO:-paper_fig9}
      --mode ${MODE:-realtime} --listen tls/0.0.0.0:7447 --zenoh-config /secrets/zenoh.json5 --key-file /secrets/run.key
      --rerun ${RERUN:-connect=rerun+http://rerun:9876/proxy} ${WAVEBED_ARGS:-}
    volumes:
      - ${RESULTS_DIR:-../results}:/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
      - ${SECRETS_DIR:-./secrets}/netem:/secrets:ro
    networks: [robot_net, controller_net]

  robot:
    <<: *node
    command: >-
      robot scenarios/${SCENARIO:-paper_fig9}.toml --run ${SCENARIO:-paper_fig9} --out /results/${SCENARIO:-paper_fig9}
      --mode ${MODE:-realtime} --connect tls/netem:7447 --zenoh-config /secrets/zenoh.json5 --key-file /secrets/run.key
      --rerun ${RERUN:-connect=rerun+http://rerun:9876/proxy} ${WAVEBED_ARGS:-}
    volumes:
      - ${RESULTS_DIR:-../results}:/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
      - ${SECRETS_DIR:-./secrets}/robot:/secrets:ro
    networks: [robot_net]

  controller:
    <<: *node
    command: >-
      controller scenarios/${SCENARIO:-paper_fig9}.toml --run ${SCENARIO:-paper_fig9} --out /results/${SCENARIO:-paper_fig9}
      --mode ${MODE:-realtime} --connect tls/netem:7447 --zenoh-config /secrets/zenoh.json5 --key-file /secrets/run.key
      --rerun ${RERUN:-connect=rerun+http://rerun:9876/proxy} ${WAVEBED_ARGS:-}
    volumes:
      - ${RESULTS_DIR:-../results}:/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
      - ${SECRETS_DIR:-./secrets}/controller:/secrets:ro
    networks: [controller_net]

networks:
  robot_net:
    internal: true  # no route out of the project, none between the two networks
  controller_net:
    internal: true
  viewer_net: {}  # the collector's port to the host (localhost only)
