"""A side node, robot or controller (DESIGN §4): its inbox, join, loops and report
around the block."""
