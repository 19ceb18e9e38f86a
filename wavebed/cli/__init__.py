"""The command line: ``wavebed COMMAND ...`` (the outermost layer).

A signal while its modules are imported ends it in one line (wavebed/cli/starting.py)."""

from wavebed.cli.starting import quiet_stops

with quiet_stops():
    from wavebed.cli.commands import main

__all__ = ["main"]
