"""Reading a saved Rerun recording back (rerun-sdk 0.41 ``RrdReader``), for tests."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader

SCALARS = "Scalars:scalars"


@dataclass
class Recording:
    """What an .rrd holds: its stores, and per entity the scalar samples and row counts."""

    recordings: list = field(default_factory=list)
    blueprints: list = field(default_factory=list)
    scalars: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    rows: dict[str, int] = field(default_factory=dict)  # temporal rows per entity
    columns: dict[str, set[str]] = field(default_factory=dict)

    def series(self, entity: str) -> tuple[np.ndarray, np.ndarray]:
        """(ticks, values) of a scalar entity, sorted by tick."""
        ticks, values = self.scalars[entity]
        order = np.argsort(ticks, kind="stable")
        return ticks[order], values[order]


def read_rrd(path: Path) -> Recording:
    reader = RrdReader(path)
    out = Recording(reader.recordings(), reader.blueprints())
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for chunk in reader.stream():
        batch = chunk.to_record_batch()
        names = set(batch.schema.names)
        out.columns.setdefault(chunk.entity_path, set()).update(names)
        if chunk.is_static or "tick" not in names:
            continue
        out.rows[chunk.entity_path] = out.rows.get(chunk.entity_path, 0) + chunk.num_rows
        if SCALARS in names:
            ticks = batch.column("tick").to_numpy()
            values = batch.column(SCALARS).flatten().to_numpy(zero_copy_only=False)
            parts.setdefault(chunk.entity_path, []).append((ticks, values))
    for entity, pieces in parts.items():
        out.scalars[entity] = (
            np.concatenate([t for t, _ in pieces]),
            np.concatenate([v for _, v in pieces]),
        )
    return out
