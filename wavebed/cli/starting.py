"""Ctrl-C or SIGTERM while the command line's modules are imported: one line, exit 130.

Importing ``wavebed.cli.commands`` (numpy and the rest) takes ~0.3-1.5 s on a
loaded machine; a signal then would end in a KeyboardInterrupt traceback
from inside an import. While :func:`quiet_stops` holds, it ends the process
with one line instead (nothing has run: no command was even parsed).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator

STARTING = b"wavebed: interrupted while starting: nothing was run or written\n"


@contextlib.contextmanager
def quiet_stops() -> Iterator[None]:
    """While inside (main thread), SIGINT and SIGTERM end the process: one line, 130."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: object) -> None:
        os.write(2, STARTING)
        os._exit(130)

    previous = {
        signum: signal.signal(signum, stop)
        for signum in (signal.SIGINT, signal.SIGTERM)
        if signal.getsignal(signum) is not signal.SIG_IGN
    }
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
