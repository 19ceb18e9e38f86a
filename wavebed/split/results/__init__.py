"""A split run on disk: checkpoints, the parts of a session, run folders, the merge
(docs/ARCHITECTURE.md "Ending and results")."""
