"""The blocks' compiled code (numba, ``@njit(cache=True)``): compiled once, then loaded.

The first use of a compiled function on a machine compiles it (and what it
calls) and writes it to numba's cache (``__pycache__`` beside the module, or
``$NUMBA_CACHE_DIR``); later processes load it. :func:`announce` tells the user
once a process, on stderr, when a first use is about to compile. Where neither
is writable (a node run as another user, a read-only install without a home),
:func:`ensure_cache_dir` points numba at a per-user folder in the temp dir,
before the first compiled module is imported (``import wavebed`` calls it): numba
refuses to define a cached function that has nowhere to go.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from typing import Any

PACKAGES = Path(__file__).resolve().parents[2]  # where robot_side, wavebed, ... are

COLD_S = 70  # s the shipped blocks take to compile, a loaded 2-core machine (ADR 0013)
NOTE = f"wavebed: compiling the blocks once (~{COLD_S} s; later runs load them from the cache)"
_told = [False]


def cached(dispatcher: Any) -> bool:
    """True when ``dispatcher`` (an njit function) is loaded or in a fresh cache."""
    if dispatcher.signatures:
        return True
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # numba's cache internals moved: say nothing
        return True


def announce(dispatcher: Any) -> None:
    """Print :data:`NOTE` on stderr once a process when ``dispatcher`` will compile."""
    if not _told[0] and not cached(dispatcher):
        _told[0] = True
        print(NOTE, file=sys.stderr, flush=True)


def _writable(folder: Path) -> bool:
    """``folder``, or its nearest existing ancestor, is writable by this process."""
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return os.access(folder, os.W_OK | os.X_OK)


def ensure_cache_dir() -> None:
    """Set ``NUMBA_CACHE_DIR`` to ``<tmp>/wavebed-numba-<uid>`` when numba's own places
    (``__pycache__`` beside the modules, then the user's cache folder) are not writable."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    if _writable(PACKAGES / "robot_side" / "__pycache__") or _writable(Path(xdg) / "numba"):
        return
    folder = Path(tempfile.gettempdir()) / f"wavebed-numba-{os.getuid()}"
    folder.mkdir(mode=0o700, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    numba = sys.modules.get("numba.core.config")
    if numba is not None:  # imported already: its config read the environment then
        numba.CACHE_DIR = str(folder)  # type: ignore[attr-defined]
