"""The processes of one interruption-campaign case: started, watched, signalled, reaped.

Every process a case starts gets a session of its own (as a terminal would
give it), and :class:`Tree` polls ``/proc`` every :data:`POLL_S` for every
descendant, so a child that outlives its parent is seen even once it has been
re-parented. A process is known by (pid, start time): a pid the kernel reuses
is another process.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

POLL_S = 0.02  # s between two looks at the process tree
# the names the launcher gives its forked nodes (wavebed.cli.forked, first 15 bytes)
FORKED_NAMES = {"wavebed-netem": "netem", "wavebed-robot": "robot", "wavebed-control": "controller"}


def wavebed_command() -> list[str]:
    """The ``wavebed`` command a user types: the venv's console script, else ``python -m``."""
    script = Path(sys.executable).with_name("wavebed")
    return [str(script)] if script.exists() else [sys.executable, "-m", "wavebed.cli"]


def _read(path: str) -> str | None:
    try:
        with open(path) as f:
            return f.read()
    except OSError:
        return None


def children(pid: int) -> list[int]:
    """The direct children of ``pid`` (every thread's), from ``/proc``."""
    found: list[int] = []
    with contextlib.suppress(OSError):
        for task in os.listdir(f"/proc/{pid}/task"):
            text = _read(f"/proc/{pid}/task/{task}/children") or ""
            found += [int(p) for p in text.split()]
    return found


def stat_of(pid: int) -> tuple[str, int] | None:
    """(state letter, start time in clock ticks) of ``pid``; None if it is gone."""
    text = _read(f"/proc/{pid}/stat")
    if not text:
        return None
    fields = text[text.rfind(")") + 2 :].split()
    return fields[0], int(fields[19])


def name_of(pid: int) -> str:
    return (_read(f"/proc/{pid}/comm") or "").strip()


@dataclass(frozen=True)
class Proc:
    """One process seen in a case: pid, kernel start time, its name when first seen."""

    pid: int
    start: int
    name: str

    def alive(self) -> bool:
        """Still running (a zombie has ended: only its exit status is left)."""
        now = stat_of(self.pid)
        return now is not None and now[1] == self.start and now[0] not in "ZX"

    def signal(self, signum: int) -> bool:
        """Send ``signum`` if this very process still runs; whether it was sent."""
        if not self.alive():
            return False
        try:
            os.kill(self.pid, signum)
        except ProcessLookupError:
            return False
        return True


@dataclass
class Tree:
    """Every descendant of the case's top processes, and when each was last seen alive."""

    roots: list[subprocess.Popen]
    seen: dict[int, Proc] = field(default_factory=dict)
    last_alive: dict[Proc, float] = field(default_factory=dict)
    names: dict[Proc, str] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _stop: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None

    def start(self) -> Tree:
        self._thread = threading.Thread(target=self._watch, daemon=True, name="tree")
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()

    def _watch(self) -> None:
        while not self._stop.is_set():
            self.poll()
            time.sleep(POLL_S)

    def poll(self) -> None:
        """One look: the roots' descendants, and every process seen before still alive."""
        with self._lock:
            todo = [p.pid for p in self.roots]
            now = time.monotonic()
            while todo:
                pid = todo.pop()
                st = stat_of(pid)
                if st is None:
                    continue
                known = self.seen.get(pid)
                if known is None or known.start != st[1]:
                    known = self.seen[pid] = Proc(pid, st[1], name_of(pid))
                if st[0] not in "ZX":
                    self.last_alive[known] = now
                    self.names[known] = name_of(pid) or self.names.get(known, known.name)
                todo += children(pid)
            for proc in list(self.last_alive):
                if proc.alive():
                    self.last_alive[proc] = now

    def name(self, proc: Proc) -> str:
        """Its latest name (a fork takes its own a moment after it starts)."""
        return self.names.get(proc, proc.name)

    def descendants(self) -> list[Proc]:
        """Every process seen but the roots."""
        roots = {p.pid for p in self.roots}
        with self._lock:
            return [p for p in self.last_alive if p.pid not in roots]

    def alive(self) -> list[Proc]:
        return [p for p in self.descendants() if p.alive()]

    def find(self, pid: int) -> Proc | None:
        """The live process seen with ``pid``."""
        with self._lock:
            found = self.seen.get(pid)
        return found if found is not None and found.alive() else None

    def node(self, role: str) -> Proc | None:
        """A forked node of ``wavebed run`` by role (its process name)."""
        for proc in self.descendants():
            if FORKED_NAMES.get(self.name(proc)) == role and proc.alive():
                return proc
        return None

    def kill_all(self) -> list[Proc]:
        """SIGKILL (and SIGCONT) every process of the case still alive; those it found."""
        with self._lock:
            left = [p for p in self.last_alive if p.alive()]
        for proc in left:
            proc.signal(signal.SIGKILL)
            proc.signal(signal.SIGCONT)
        return left


def start(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.Popen:
    """A command in a session of its own, its output captured (bytes)."""
    return subprocess.Popen(
        cmd,
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        env=env,
    )


class Output:
    """A process's stdout and stderr read by threads as it runs (no pipe ever fills)."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.parts: dict[str, list[bytes]] = {"stdout": [], "stderr": []}
        self._threads = [
            threading.Thread(target=self._drain, args=(name,), daemon=True) for name in self.parts
        ]
        for thread in self._threads:
            thread.start()

    def _drain(self, name: str) -> None:
        stream = getattr(self.proc, name)
        for chunk in iter(lambda: stream.read1(65536), b""):
            self.parts[name].append(chunk)

    def text(self, name: str) -> str:
        for thread in self._threads:
            thread.join(timeout=2.0)
        return b"".join(self.parts[name]).decode(errors="replace")
