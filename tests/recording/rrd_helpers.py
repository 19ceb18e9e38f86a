"""Reading a saved Rerun recording back (rerun-sdk 0.41 ``RrdReader``), and looking at
it in the real viewer (``empty_views``), for tests."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader

from wavebed.recording import screenshot
from wavebed.recording.view import Layout

SCALARS = "Scalars:scalars"
PLOTTED_COLUMNS = 0.5  # a plot: series colour in at least half its pixel columns
PLOTTED_3D = 0.005  # the 3D view: the arm's colours in at least 0.5 % of its pixels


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


def empty_views(rrd: Path, plan: Layout, png: Path, display: str) -> list[str]:
    """The views of ``plan`` that show no data when the viewer opens ``rrd`` on X
    ``display`` ("name: score"); the screenshot is saved to ``png`` (path printed)."""
    screenshot.render(rrd, png, display)
    print(f"screenshot: {png}")
    image = screenshot.load_png(png)
    assert image.shape[:2] == (2160, 3840)  # 1920×1080 at the viewer's scale 2
    empty = []
    for rect in screenshot.view_rects(plan):
        score = screenshot.plotted(image, rect)
        if score < (PLOTTED_COLUMNS if rect.is_plot else PLOTTED_3D):
            empty.append(f"{rect.name}: {score:.3f}")
    return empty


def chunks_per_entity(path: Path) -> dict[str, int]:
    """How many chunks of each entity the file holds (a compacted recording: a few)."""
    counts: dict[str, int] = {}
    for chunk in RrdReader(str(path)).stream():
        name = str(chunk.entity_path)
        counts[name] = counts.get(name, 0) + 1
    return counts
