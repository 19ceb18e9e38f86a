"""The blocks' compiled code (numba, ``@njit(cache=True)``): compiled once, then loaded.

The first use of a compiled function on a machine compiles it (and what it
calls) and writes it to numba's cache (``__pycache__`` beside the module, or
``$NUMBA_CACHE_DIR``); later processes load it. :func:`announce` tells the user
once a process, on stderr, when a first use is about to compile.
"""

from __future__ import annotations

import sys
from typing import Any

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
