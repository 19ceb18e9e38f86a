# A sweep on a Dask cluster in Docker (docs/decisions/0009-sweeps-on-dask.md): a scheduler, two
# workers and a `sweep` service, the client, which runs `wavebed sweep --executor
# dask=tcp://scheduler:8786` and writes $RESULTS_DIR/<SCENARIO>_sweep/. On
# several hosts, run the scheduler and the workers there instead
# (docs/decisions/0009-sweeps-on-dask.md).
#
# The wavebed image holds no Dask; this profile mounts Dask and its
# dependencies, installed once on the host for the image's Python (3.11,
# manylinux), from docker/wheels/dask-site (gitignored), on PYTHONPATH:
#
#   pip install --target docker/wheels/dask-site --only-binary=:all: \
#       --python-version 3.11 --implementation cp --platform manylinux2014_x86_64 \
#       --platform manylinux_2_17_x86_64 --platform manylinux_2_28_x86_64 \
#       'dask[distributed]>=2024.1'
#   docker-compose -f docker/compose.dask.yaml up --abort-on-container-exit --exit-code-from sweep
#   SCENARIO=paper_fig6 SWEEP_ARGS="--grid controller.K2=0.1:0.6:6 --set t_end=5" docker-compose ...
#
# Variables: SCENARIO (default paper_fig9), SWEEP_ARGS (the grid and any
# --set; default a 3 x 3 grid of 2 s runs), RESULTS_DIR (default ../results),
# SCENARIOS_DIR, DASK_SITE (default ./wheels/dask-site), WAVEBED_UID/GID,
# WAVEBED_IMAGE. The rows are the same as a local `wavebed sweep` gives.
version: "3.8"

x-dask: &dask
  image: ${WAVEBED_IMAGE:-wavebed:latest}
  user: "${WAVEBED_UID:-1000}:${WAVEBED_GID:-1000}"
  init: true
  environment:
    PYTHONPATH: /opt/dask-site
  volumes:
    - ${DASK_SITE:-./wheels/dask-site}:/opt/dask-site:ro
  networks: [dask_net]

services:
  scheduler:
    <<: *dask
    entrypoint: ["python3", "-m", "dask"]
    command: ["scheduler", "--port", "8786", "--no-dashboard"]

  worker1: &worker
    <<: *dask
    entrypoint: ["python3", "-m", "dask"]
    command: ["worker", "tcp://scheduler:8786", "--nthreads", "1", "--name", "worker1",
              "--no-dashboard"]
    depends_on: [scheduler]

  worker2:
    <<: *worker
    command: ["worker", "tcp://scheduler:8786", "--nthreads", "1", "--name", "worker2",
              "--no-dashboard"]

  sweep:
    <<: *dask
    command: >-
      sweep scenarios/${SCENARIO:-paper_fig9}.toml
      ${SWEEP_ARGS:---set t_end=2 --grid controller.K2=0.1:0.3:3 --grid robot.damping=0.1:0.2:3}
      --executor dask=tcp://scheduler:8786 --out /results/${SCENARIO:-paper_fig9}_sweep
    volumes:
      - ${DASK_SITE:-./wheels/dask-site}:/opt/dask-site:ro
      - ${RESULTS_DIR:-../results}:/results
      - ${SCENARIOS_DIR:-../scenarios}:/wavebed/scenarios:ro
    depends_on: [worker1, worker2]

networks:
  dask_net:
    internal: true  # the cluster talks to itself only
