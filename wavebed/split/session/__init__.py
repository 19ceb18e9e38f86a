"""What the nodes of a session share (docs/ARCHITECTURE.md "Sessions and the wire"): its keys,
the node options, the sealed sending half, liveness, status lines, and the clock offset
measured at join."""
