"""Per-tick signal logs, preallocated: ``write(k, *values)`` fills row k."""

from __future__ import annotations

import numpy as np


class SignalLog:
    """Named columns of shape (steps, width); width 0 means a scalar signal."""

    def __init__(self, steps: int, widths: dict[str, int]):
        self.names = list(widths)
        self.columns = [np.full((steps, w) if w else steps, np.nan) for w in widths.values()]
        self.rows = 0

    def write(self, k: int, *values) -> None:
        for column, value in zip(self.columns, values):  # noqa: B905 (hot path)
            column[k] = value
        self.rows = k + 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows written so far, one array per signal."""
        return {n: c[: self.rows] for n, c in zip(self.names, self.columns, strict=True)}
