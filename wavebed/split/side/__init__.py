"""A side node, robot or controller (docs/ARCHITECTURE.md "Blocks and nodes"): its inbox, join,
loops and report around the block."""
