"""Per-tick signal logs.

``write(k, *values)`` keeps references to the tick's arrays (the blocks hand
out fresh arrays every tick and never change them afterwards) and copies
them into preallocated columns a chunk at a time: one ``np.stack`` per
signal per chunk instead of one row copy per signal per tick.
"""

from __future__ import annotations

import numpy as np

CHUNK = 64  # rows; a flush of 64 costs ~80 µs, small enough for a real-time tick


class SignalLog:
    """Named columns of shape (steps, width); width 0 means a scalar signal."""

    def __init__(self, steps: int, widths: dict[str, int]):
        self.names = list(widths)
        self.columns = [np.full((steps, w) if w else steps, np.nan) for w in widths.values()]
        self.rows = 0
        self._pending: list[tuple] = []
        self._flushed = 0

    def write(self, k: int, *values) -> None:
        """Record the values of tick k (ticks are written in order from 0)."""
        pending = self._pending
        pending.append(values)
        self.rows = k + 1
        if len(pending) >= CHUNK:
            self.flush()

    def flush(self) -> None:
        """Copy the pending rows into the columns."""
        pending, start = self._pending, self._flushed
        if not pending:
            return
        stop = start + len(pending)
        for i, column in enumerate(self.columns):
            column[start:stop] = [row[i] for row in pending]
        self._flushed = stop
        pending.clear()

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows written so far, one array per signal."""
        self.flush()
        return {n: c[: self.rows] for n, c in zip(self.names, self.columns, strict=True)}
