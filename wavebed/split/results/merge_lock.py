"""Exactly one merger of a session (docs/ARCHITECTURE.md "Ending and results").

Whoever merges first creates :data:`LOCK` with ``O_EXCL`` (it names the
session); every other process sees it and leaves the merge alone.
"""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path

from wavebed.split.results.parts import read_json

LOCK = "merge.lock"


def take_lock(folder: Path, session: str) -> bool:
    """Become the one merger of ``session`` in ``folder``; False if another process is.
    A lock whose merger is gone (its pid, on this host, no longer runs) and that wrote
    no summary is taken over: that merge never finished."""
    try:
        fd = os.open(folder / LOCK, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        if not _unfinished_by_a_gone_merger(folder):
            return False
        (folder / LOCK).unlink(missing_ok=True)
        return take_lock(folder, session)
    with os.fdopen(fd, "w") as f:
        json.dump({"session": session, "pid": os.getpid(), "host": socket.gethostname()}, f)
    return True


def _unfinished_by_a_gone_merger(folder: Path) -> bool:
    """The lock in ``folder`` is of a merger of this host that is gone, and no summary
    was written (a finished merge keeps its lock: "merged there already")."""
    lock = read_json(folder / LOCK)
    pid = lock.get("pid")
    if (folder / "summary.json").exists() or lock.get("host") != socket.gethostname():
        return False
    if not isinstance(pid, int) or pid <= 0 or pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # runs, as another user
        return False
    return False
