"""The exit codes of every ``wavebed`` command, and what maps onto them.

0 a complete run, whatever its status; 1 an error or a peer lost; 2 bad input
(one line on stderr, :func:`bad_input`); 130 interrupted, by Ctrl-C or by
SIGTERM, both by the one rule of :mod:`wavebed.core.stops` (its ``Stop`` is a
KeyboardInterrupt). docs/guide/exit-codes.md says the same.
"""

from __future__ import annotations

import os
import sys

COMPLETE, FAILED, BAD_INPUT, INTERRUPTED = 0, 1, 2, 130

HELP = """\
exit codes:
  0    a complete run, whatever its status (converged, bounded or diverged)
  1    an error, or a peer lost (a side or the proxy stopped answering)
  2    bad input: a scenario value, a command-line option, a file, a port in use
  130  interrupted (Ctrl-C, SIGTERM)
"""


def bad_input(message: str) -> int:
    """Print ``wavebed: error: message`` as one line on stderr; BAD_INPUT."""
    print(f"wavebed: error: {' '.join(message.split())}", file=sys.stderr)
    return BAD_INPUT


def stdout_closed() -> int:
    """stdout's reader went away (``| head``): the rest of the output goes nowhere
    (no second BrokenPipeError when Python flushes at exit); FAILED, as Python's
    own recipe exits (docs: "Note on SIGPIPE")."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
    return FAILED
