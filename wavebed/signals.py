"""Per-tick signal logs, preallocated, filled from arrays updated in place."""

from __future__ import annotations

import numpy as np


class SignalLog:
    """Copies each source array into row k of its log on ``write(k)``.

    ``sources`` maps a signal name to an array the owning block updates in
    place every tick; the log never allocates per tick.
    """

    def __init__(self, steps: int, sources: dict[str, np.ndarray]):
        self._pairs = [
            (np.full((steps, *np.shape(src)), np.nan), src) for src in sources.values()
        ]
        self.names = list(sources)
        self.rows = 0

    def write(self, k: int) -> None:
        for log, src in self._pairs:
            log[k] = src
        self.rows = k + 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows written so far, one array per signal (1-wide ones flattened)."""
        out = {}
        for name, (log, _) in zip(self.names, self._pairs, strict=True):
            rows = log[: self.rows]
            out[name] = rows[:, 0] if rows.ndim == 2 and rows.shape[1] == 1 else rows
        return out
