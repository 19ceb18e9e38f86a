"""Network emulation: delay models and the release-time rule (docs/ARCHITECTURE.md "Time and
delay")."""
