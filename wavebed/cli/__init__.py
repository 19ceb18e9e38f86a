"""The command line: ``wavebed COMMAND ...`` (the outermost layer)."""

from wavebed.cli.commands import main

__all__ = ["main"]
