"""A split run on disk: checkpoints, the parts of a session, run folders, the merge (DESIGN §4)."""
