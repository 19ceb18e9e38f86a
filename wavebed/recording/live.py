"""Live Rerun logging off the control loop: a low-priority logger process fed by a pipe.

The loop's end is :class:`LivePipe`. ``put(message)`` pickles one window of
new rows (a dict of numpy arrays, a few tens of µs every ``WINDOW`` ticks)
and writes what the pipe takes at once, non-blocking; ``pump()`` writes more
of what waits. The loop never waits for the logger and does no Rerun work.
What the pipe (1 MiB) does not take waits in the node's memory, up to
``MAX_PENDING`` bytes; in real time a window beyond that is **dropped and
counted** (``dropped``, ``dropped_rows``; the node prints them at its end),
in virtual time the loop waits instead, so the recording is complete.
``close()`` (after the loop) writes the rest, blocking, and waits for the
logger to flush its sink.

The logger process (``python -m wavebed.recording.logger``) is spawned with
``posix_spawn`` as SCHED_OTHER, so it never runs with the node's SCHED_FIFO
(wavebed.split.realtime.scheduling), then sets nice 19 and every CPU. It ignores SIGINT
and SIGTERM and ends at the pipe's end of file, so a Ctrl-C loses nothing
the loop handed over. It opens the run's Rerun stream (application
``wavebed``, the run's recording id: the same recording as before) and hands
each message to a sender: ``SideSender`` or ``NetemSender``
(docs/decisions/0011-rerun-logging-off-the-loop.md).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import pickle
import signal
import struct
import sys
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

WINDOW = 100  # ticks (or packets) per message (100 ms at 1 kHz)
PIPE_BYTES = 1 << 20  # the pipe's capacity, asked of the kernel (its default is 64 KiB)
MAX_PENDING = 64 << 20  # bytes waiting in the node beyond the pipe; then windows are dropped
NICE = 19
_HEADER = struct.Struct("<Q")
_SRC = str(Path(__file__).resolve().parents[2])  # the root the wavebed package is imported from


@dataclass(frozen=True)
class LiveReport:
    """How a logger ended: messages and rows dropped (real time), its exit code."""

    dropped: int
    dropped_rows: int
    exit_code: int | None


class LivePipe:
    """The loop's end of a logger process; ``spec``: what the logger opens (``open_sender``)."""

    def __init__(self, spec: tuple, realtime: bool, max_pending: int = MAX_PENDING):
        read_fd, self.fd = os.pipe()
        with contextlib.suppress(OSError):  # else the default; MAX_PENDING still bounds it
            fcntl.fcntl(self.fd, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
        self.pid = _spawn_logger(read_fd)
        os.close(read_fd)
        self.realtime, self.max_pending = realtime, max_pending
        self.pending: deque[tuple[memoryview, int]] = deque()  # (bytes left, rows)
        self.pending_bytes = 0
        self.dropped = self.dropped_rows = 0
        self.broken = False
        self._write_blocking(_frame(spec))
        os.set_blocking(self.fd, not realtime)

    def put(self, message: Any, rows: int) -> None:
        """Hand a message (``rows``: the rows it carries) to the logger; real time: never blocks."""
        data = _frame(message)
        if self.broken or (self.realtime and self.pending_bytes + len(data) > self.max_pending):
            self.dropped, self.dropped_rows = self.dropped + 1, self.dropped_rows + rows
            return
        self.pending.append((memoryview(data), rows))
        self.pending_bytes += len(data)
        self.pump()

    def pump(self) -> None:
        """Write what the pipe takes now (real time), or everything (virtual time)."""
        while self.pending:
            head, rows = self.pending[0]
            try:
                written = os.write(self.fd, head)
            except BlockingIOError:
                return
            except BrokenPipeError:  # the logger is gone: what waits is lost
                self.broken = True
                self.dropped += len(self.pending)
                self.dropped_rows += sum(r for _, r in self.pending)
                self.pending.clear()
                self.pending_bytes = 0
                return
            self.pending_bytes -= written
            if written == len(head):
                self.pending.popleft()
            else:
                self.pending[0] = (head[written:], rows)

    def close(self, timeout_s: float = 120.0) -> LiveReport:
        """After the loop: write what waits, end the pipe, wait for the logger to finish."""
        os.set_blocking(self.fd, True)
        self.pump()
        os.close(self.fd)
        return LiveReport(self.dropped, self.dropped_rows, _wait(self.pid, timeout_s))

    def _write_blocking(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            view = view[os.write(self.fd, view) :]


def _frame(message: Any) -> bytes:
    body = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    return _HEADER.pack(len(body)) + body


def read_frame(stream: BinaryIO) -> Any | None:
    header = stream.read(_HEADER.size)
    if len(header) < _HEADER.size:
        return None  # end of file: the node is done (or gone)
    (size,) = _HEADER.unpack(header)
    return pickle.loads(stream.read(size))


def _spawn_logger(read_fd: int) -> int:
    """``python -m wavebed.recording.logger`` reading ``read_fd`` as stdin, SCHED_OTHER."""
    argv = [sys.executable, "-m", "wavebed.recording.logger"]
    path = os.environ.get("PYTHONPATH")
    env = {**os.environ, "PYTHONPATH": _SRC + (os.pathsep + path if path else "")}
    actions = [(os.POSIX_SPAWN_DUP2, read_fd, 0)]
    scheduler = (os.SCHED_OTHER, os.sched_param(0))  # not the node's SCHED_FIFO
    pid = os.posix_spawn(sys.executable, argv, env, file_actions=actions, scheduler=scheduler)
    with contextlib.suppress(OSError):  # nice 19 from the start, its imports too
        os.setpriority(os.PRIO_PROCESS, pid, NICE)
    return pid


def _wait(pid: int, timeout_s: float) -> int | None:
    """The logger's exit code; None (and killed) if it is not done within ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status)
        time.sleep(0.02)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    return None


def lower_priority() -> None:
    """The logger: ordinary scheduling (again, if spawned otherwise), nice 19, every CPU."""
    if os.sched_getscheduler(0) != os.SCHED_OTHER:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    os.nice(NICE - os.nice(0))
    with contextlib.suppress(OSError):  # a cpuset that allows fewer: keep what was inherited
        os.sched_setaffinity(0, range(os.cpu_count() or 1))  # not pinned to the node's CPU


def open_sender(spec: tuple):
    """The logger's sender for ``spec``: ``("side", …)`` or ``("netem", …)``."""
    kind, *args = spec
    if kind == "side":
        from wavebed.recording.side_recorder import SideSender

        return SideSender(*args)
    from wavebed.recording.netem_recorder import NetemSender

    return NetemSender(*args)
