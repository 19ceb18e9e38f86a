"""Network emulation: delay models and the release-time rule (DESIGN §3)."""
