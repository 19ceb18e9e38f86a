"""What the nodes of a session share (DESIGN §4, §5): its keys, the node options, the
sealed sending half, liveness, status lines, and the clock offset measured at join."""
