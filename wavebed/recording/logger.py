"""The logger process of a node's live Rerun log (``python -m wavebed.recording.logger``).

Started by :class:`wavebed.recording.live.LivePipe`
(docs/decisions/0011-rerun-logging-off-the-loop.md): lowers itself (SCHED_OTHER, nice 19, every
CPU), ignores SIGINT/SIGTERM, reads the spec and then the messages from stdin and hands them to the
sender until end of file; then flushes and closes the sink.
"""

from __future__ import annotations

import signal
import sys

from wavebed.recording import live
from wavebed.recording.live import read_frame


def main() -> int:
    """The logger process: messages from stdin into the run's Rerun stream until end of file."""
    live.lower_priority()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)  # the node ends us by closing the pipe
    stream = sys.stdin.buffer
    spec = read_frame(stream)
    if spec is None:
        return 0
    sender = live.open_sender(spec)
    try:
        while (message := read_frame(stream)) is not None:
            sender.handle(message)
    finally:
        sender.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
