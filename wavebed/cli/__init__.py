"""The command line: ``wavebed COMMAND ...`` (the outermost layer).

A signal while its modules are imported ends it in one line (wavebed.core.stops.exit_on_stop)."""

from wavebed.core.stops import exit_on_stop

with exit_on_stop():
    from wavebed.cli.commands import main

__all__ = ["main"]
