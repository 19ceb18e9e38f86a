# wavebed through a Zenoh router (docs/ARCHITECTURE.md "Beyond one machine"): robot, controller and
# the netem proxy each on a network of its own, joined only by `wavebed router`, which is
# on all three. The nodes are Zenoh clients of the router (--router), so none
# of them has a route to another; the router forwards Zenoh messages and
# nothing else. The session handshake and the MAC on every message are the
# nodes' own and unchanged (the run key: --key-file, from make-secrets.sh).
# The links to the router are plain TCP here (docker/compose.yaml shows mutual
# TLS with passwords and access control between the nodes and the proxy; a
# router would need a certificate of its own for that).
#
#   docker/make-secrets.sh                          # the run key (and TLS material)
#   docker compose -f docker/compose.router.yaml up --abort-on-container-exit
#   SCENARIO=paper_fig8 MODE=virtual WAVEBED_ARGS="--set t_end=5" docker compose -f ... up
#
# Variables as in docker/compose.yaml: SCENARIO (default paper_fig9), MODE
# (realtime by default, or virtual), WAVEBED_ARGS (more options for the three
# nodes), RESULTS_DIR, SCENARIOS_DIR, SECRETS_DIR, WAVEBED_UID/WAVEBED_GID,
# WAVEBED_IMAGE, WAVEBED_OUT (the nodes' --out under results/; default: each
# session its own folder, results/<scenario>/<UTC time>-<session>). No Rerun
# collector here (--rerun off).
version: "3.8"

x-node: &node
  image: ${WAVEBED_IMAGE:-wavebed:latest}
  user: "${WAVEBED_UID:-1000}:${WAVEBED_GID:-1000}"
  init: true
  cap_add: [SYS_NICE]  # real time: the nodes raise their priority
  environment:
    WAVEBED_OUT: ${WAVEBED_OUT:-}  # the nodes' --out; empty: their session's own folder
  stop_grace_period: 30s
  depends_on: [router]

services:
  router:
    image: ${WAVEBED_IMAGE:-wavebed:latest}
    user: "${WAVEBED_UID:-1000}:${WAVEBED_GID:-1000}"
    init: true
    command: ["router", "--listen", "tcp/0.0.0.0:7447"]
    networks: [robot_net, controller_net, netem_net]

  netem:
    <<: *node
    command: >-
      netem scenarios/${SCENARIO:-paper_fig9}.toml --run ${SCENARIO:-paper_fig9}
      --mode ${MODE:-realtime} --router tcp/router:7447 --key-file /secrets/run.key --rerun off ${WAVEBED_ARGS:-}
    volumes:
      - ${RESULTS_DIR:-../results}:/wavebed/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
      - ${SECRETS_DIR:-./secrets}/netem/run.key:/secrets/run.key:ro
    networks: [netem_net]

  robot:
    <<: *node
    command: >-
      robot scenarios/${SCENARIO:-paper_fig9}.toml --run ${SCENARIO:-paper_fig9}
      --mode ${MODE:-realtime} --router tcp/router:7447 --key-file /secrets/run.key --rerun off ${WAVEBED_ARGS:-}
    volumes:
      - ${RESULTS_DIR:-../results}:/wavebed/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
      - ${SECRETS_DIR:-./secrets}/robot/run.key:/secrets/run.key:ro
    networks: [robot_net]

  controller:
    <<: *node
    command: >-
      controller scenarios/${SCENARIO:-paper_fig9}.toml --run ${SCENARIO:-paper_fig9}
      --mode ${MODE:-realtime} --router tcp/router:7447 --key-file /secrets/run.key --rerun off ${WAVEBED_ARGS:-}
    volumes:
      - ${RESULTS_DIR:-../results}:/wavebed/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
      - ${SECRETS_DIR:-./secrets}/controller/run.key:/secrets/run.key:ro
    networks: [controller_net]

networks:
  robot_net:
    internal: true  # no route out of the project, none to the other two networks
  controller_net:
    internal: true
  netem_net:
    internal: true
