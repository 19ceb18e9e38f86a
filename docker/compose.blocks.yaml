# Your own blocks ("package.module:Class", docs/guide/writing-a-block.md) in the three node
# containers: the image holds wavebed, not your code, so this override mounts
# your package read-only as /blocks/$BLOCKS_PACKAGE and puts /blocks on
# PYTHONPATH. docker/compose.yaml is left as it is.
#
#   BLOCKS_DIR=examples docker/run.sh   # run.sh adds this file and sets both variables
#   BLOCKS_DIR=$PWD/examples BLOCKS_PACKAGE=examples \
#       docker-compose -f docker/compose.yaml -f docker/compose.blocks.yaml up
#
# BLOCKS_DIR: your package's folder (absolute, or relative to docker/);
# BLOCKS_PACKAGE: the name the scenario imports it by (run.sh: the folder's
# name), e.g. controller.block = "examples.pd_wave:PDWaveController" with
# BLOCKS_DIR=examples. All three nodes load the block: each checks the
# scenario before it joins. The Rerun collector does not need it.
version: "3.8"

x-blocks: &blocks
  environment:
    PYTHONPATH: /blocks
  volumes:
    - ${BLOCKS_DIR:?set BLOCKS_DIR to the folder of your package}:/blocks/${BLOCKS_PACKAGE:?set BLOCKS_PACKAGE to its import name}:ro

services:
  netem: *blocks
  robot: *blocks
  controller: *blocks
