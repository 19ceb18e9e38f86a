"""``wavebed run``'s nodes as forks of it: no interpreter start, no imports of their own.

A node started as ``python -m wavebed.cli ROLE ...`` spends ~0.3 s of CPU
(more on a slow VM) starting an interpreter and importing numpy and the
wavebed modules before it opens its transport; three of them share two
cores. :class:`ForkedNode` forks ``wavebed run`` instead, once its own imports
are done and the scenario is checked, and the child runs the very command
line it would have been given (``wavebed.cli.commands.main(argv)``), its
stdout and stderr in its log. docs/decisions/0003-forked-nodes.md.

A fork is safe only before any thread with locks exists in the launcher:
:func:`fork_is_safe` says whether one does (a Python thread, rerun-sdk,
whose import starts native threads, or Zenoh, whose sessions leave
threads); :meth:`ForkedNode.start` refuses otherwise, and
:func:`start_node` then starts the node as before, as ``python -m
wavebed.cli ARGV`` (``wavebed run`` called from a program that has threads
or has imported rerun or Zenoh, a test session). numpy's OpenBLAS pool is
the one thread allowed: OpenBLAS stops it around ``fork`` itself
(``pthread_atfork``).

:class:`ForkedNode` has the part of :class:`subprocess.Popen` the launcher
uses (``pid``, ``returncode``, ``poll``, ``wait``, ``send_signal``, ``kill``),
with Popen's conventions: ``-N`` for a child ended by signal ``N``, and
:class:`subprocess.TimeoutExpired` from a ``wait`` that timed out.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Sequence
from typing import IO, Protocol

_FORK = multiprocessing.get_context("fork")
PR_SET_NAME = 15  # <linux/prctl.h>
# rerun-sdk's import starts 3 native threads; a Zenoh session, once opened, leaves its
# runtime's threads behind after close (both measured in /proc/self/task)
THREADED_MODULES = ("rerun", "rerun_bindings", "zenoh")


class Process(Protocol):
    """What the launcher needs of a child: a :class:`ForkedNode`, or a ``subprocess.Popen``."""

    @property
    def returncode(self) -> int | None: ...
    def poll(self) -> int | None: ...
    def wait(self, timeout: float | None = None) -> int: ...
    def send_signal(self, signum: int) -> None: ...
    def kill(self) -> None: ...


def start_node(argv: Sequence[str], log: IO[str]) -> Process:
    """``wavebed <argv...>`` as a child writing into ``log``: forked when that is safe,
    else a new interpreter (``python -m wavebed.cli``)."""
    if fork_is_safe():
        return ForkedNode(argv, log).start()
    cmd = [sys.executable, "-m", "wavebed.cli", *argv]
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)


def fork_is_safe() -> bool:
    """Whether this process may fork: one Python thread, and no library that runs threads."""
    return threading.active_count() == 1 and not any(m in sys.modules for m in THREADED_MODULES)


class ForkedNode:
    """A node forked from this process, running ``wavebed <argv...>`` into ``log``.

    ``argv``: the node's command line after ``wavebed`` (``["robot", SCENARIO, ...]``).
    The child's exit code is the command's; an exception that escapes it is
    printed to the log and ends the child with 1.
    """

    def __init__(self, argv: Sequence[str], log: IO[str]) -> None:
        self.argv = list(argv)
        self._process = _FORK.Process(
            target=_run_command, args=(self.argv, log.fileno()), name=f"wavebed-{argv[0]}"
        )

    def start(self) -> ForkedNode:
        if not fork_is_safe():
            raise RuntimeError("wavebed run: a thread is running; forking a node now is unsafe")
        self._process.start()  # flushes stdout and stderr first: nothing is written twice
        return self

    @property
    def pid(self) -> int:
        return self._process.pid or 0

    @property
    def returncode(self) -> int | None:
        return self._process.exitcode

    def poll(self) -> int | None:
        """The exit code if the child has ended, else None (it is reaped when it has)."""
        return self._process.exitcode

    def wait(self, timeout: float | None = None) -> int:
        """Wait for the child's end; :class:`subprocess.TimeoutExpired` after ``timeout`` s."""
        self._process.join(timeout)
        code = self._process.exitcode
        if code is None:
            raise subprocess.TimeoutExpired(self.argv, timeout or 0.0)
        return code

    def send_signal(self, signum: int) -> None:
        if self._process.exitcode is None:
            os.kill(self.pid, signum)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def _name_process(name: str) -> None:
    """The name ``top``, ``ps -o comm`` and ``pgrep`` show (its first 15 bytes; Linux
    ``prctl(PR_SET_NAME)``): a fork's command line is still its launcher's."""
    with contextlib.suppress(OSError, AttributeError):  # not Linux: the launcher's name
        ctypes.CDLL(None).prctl(PR_SET_NAME, name.encode()[:15], 0, 0, 0)


def _run_command(argv: list[str], log_fd: int) -> None:
    """The forked child: its output into the log, then the command (its return value
    becomes the exit code through SystemExit). SIGINT and SIGTERM keep the launcher's
    handlers (wavebed.core.stops.install_stop_handlers: remembered, raised once
    where the node may stop), so a stop that comes before the node installs its own
    is not lost, and never kills it without its results."""
    os.dup2(log_fd, sys.stdout.fileno())
    os.dup2(log_fd, sys.stderr.fileno())
    _name_process(f"wavebed-{argv[0]}")
    sys.argv = [sys.argv[0], *argv]
    from wavebed.cli.commands import main

    sys.exit(main(argv))
