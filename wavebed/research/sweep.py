"""Parameter sweeps: the in-process engine over a grid, in parallel, resumable.

``wavebed sweep SCENARIO --grid KEY=start:stop:count [--grid ...] [--seeds N]``
runs every grid point (the product of the grids) for seeds 0..N-1 and writes,
in the output directory:

- ``sweep.csv``: one row per run, appended (and flushed) as each run finishes:
  the grid values, seed, status, final error, settling time, max |q|, min
  channel energy (``analysis.channel_energy_balance``), T_M and the K2 bound
  of Thm 3 / Cor. 1, wall time and the pid of the process that ran it;
- ``sweep.json``: what was swept (scenario file and its hash, fixed overrides);
- ``map.png``: the stability map over two grid keys (``wavebed.research.sweep_map``).

Rerunning the same command skips the rows already in ``sweep.csv``, so a sweep
stopped by Ctrl-C (or a crash) resumes where it was. A grid is
``KEY=start:stop:count`` (``count`` values, ends included) or ``KEY=v1,v2,...``
(TOML values, e.g. ``architecture=scattering,position_feedback``).

The runs execute in local worker processes or on a Dask cluster
(``wavebed.research.executors``, docs/decisions/0009-sweeps-on-dask.md); the rows are the same
either way (bar ``wall_s`` and ``pid``), in the order the runs finished.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import logging
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from netem.delay import scenario_delay
from wavebed.analysis.metrics import STATUS_RANK
from wavebed.core.scenario import Scenario
from wavebed.core.scenario_load import load_scenario
from wavebed.core.schema import ScenarioError, parse_override
from wavebed.research.executors import LOCAL, Executor, run_tasks
from wavebed.research.progress import Progress
from wavebed.research.sweep_task import RESULT_COLUMNS, Task

log = logging.getLogger(__name__)

# The bounds of a sweep, checked before it starts (docs/guide/research.md "Sweeps"): runs
# (points x seeds) and ticks in all (each run's steps x robot.substeps; 10^9 is hours of
# one core at the compiled engine's ~15 µs per tick of paper_fig9).
MAX_SWEEP_RUNS = 10_000
MAX_SWEEP_TICKS = 10**9


@dataclass(frozen=True)
class Grid:
    """One swept key and its values as TOML text (what ``--set`` would get)."""

    key: str
    values: tuple[str, ...]


def parse_grid(spec: str) -> Grid:
    """``KEY=start:stop:count`` or ``KEY=v1,v2,...`` → Grid; ScenarioError if malformed."""
    key, sep, text = spec.partition("=")
    key = key.strip()
    if not sep or not key or not text.strip():
        raise ScenarioError(f"--grid {spec!r}: expected KEY=start:stop:count or KEY=v1,v2,...")
    parts = text.split(":")
    if len(parts) == 1:
        return Grid(key, tuple(v.strip() for v in text.split(",")))
    if len(parts) != 3:
        raise ScenarioError(f"--grid {spec!r}: expected KEY=start:stop:count")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ScenarioError(
            f"--grid {spec!r}: start and stop are numbers, count a whole number"
        ) from None
    if count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise ScenarioError(f"--grid {spec!r}: count must be >= 1, start and stop finite")
    if count > MAX_SWEEP_RUNS:
        raise ScenarioError(
            f"--grid {spec!r}: {count:,} values, above a sweep's bound of {MAX_SWEEP_RUNS:,} runs"
        )
    whole = all("." not in p and "e" not in p.lower() for p in parts[:2])
    values = np.linspace(start, stop, count)
    if whole and all(float(v).is_integer() for v in values):
        return Grid(key, tuple(str(int(v)) for v in values))
    return Grid(key, tuple(f"{v:.12g}" for v in values))


def check_size(grids: list[Grid], seeds: int, ticks_per_run: int) -> int:
    """The number of runs of a sweep; ScenarioError naming the option above the bounds
    (:data:`MAX_SWEEP_RUNS` runs, :data:`MAX_SWEEP_TICKS` ticks from the base scenario's
    ``ticks_per_run``: steps x substeps)."""
    points = math.prod(len(g.values) for g in grids)
    runs = points * seeds
    shape = " x ".join(str(len(g.values)) for g in grids)
    if runs > MAX_SWEEP_RUNS:
        raise ScenarioError(
            f"--grid/--seeds: {shape} points x {seeds} seed(s) = {runs:,} runs, above a "
            f"sweep's bound of {MAX_SWEEP_RUNS:,}; fewer values or seeds"
        )
    if runs * ticks_per_run > MAX_SWEEP_TICKS:
        raise ScenarioError(
            f"--grid/--seeds: {runs:,} runs of {ticks_per_run:,} ticks (t_end/dt x "
            f"robot.substeps) = {runs * ticks_per_run:,} ticks, above a sweep's bound of "
            f"{MAX_SWEEP_TICKS:,}; fewer runs or shorter ones"
        )
    return runs


def plan(
    scenario: Path,
    overrides: list[str],
    grids: list[Grid],
    seeds: int,
    check_longest: Callable[[Scenario], None] | None = None,
) -> list[Task]:
    """Every (point, seed) of the sweep; each point is checked up front (and the ticks
    of all of them against :data:`MAX_SWEEP_TICKS`); ``check_longest``: a check of the
    run's memory and blocks (``wavebed.cli.checks.check_run``), made on the point of the
    most ticks."""
    keys = tuple(g.key for g in grids)
    if len(set(keys)) != len(keys):
        raise ScenarioError("--grid: a key is swept twice")
    check_size(grids, seeds, 0)
    for g in grids:
        for value in g.values:
            parse_override(f"{g.key}={value}")
    tasks, ticks, longest = [], 0, None
    runs = math.prod(len(g.values) for g in grids) * seeds
    if runs >= 200:  # ~1 s of checks or more: say why nothing runs yet
        log.info("sweep: %d runs; checking each before the first starts", runs)
    for point in itertools.product(*(g.values for g in grids)):
        for seed in range(seeds):
            task = Task(str(scenario.resolve()), tuple(overrides), keys, point, seed)
            point_scenario = load_scenario(task.scenario, task.all_overrides())  # fails now,
            for channel in ("T1", "T2"):  # not mid-sweep; so does a delay reaching t_end
                scenario_delay(point_scenario, channel)
            ticks += point_scenario.steps * point_scenario.robot.substeps
            if longest is None or point_scenario.steps > longest.steps:
                longest = point_scenario
            tasks.append(task)
    if ticks > MAX_SWEEP_TICKS:
        raise ScenarioError(
            f"--grid/--seeds: {runs:,} runs of {ticks:,} ticks in all (t_end/dt x "
            f"robot.substeps), above a sweep's bound of {MAX_SWEEP_TICKS:,}; fewer runs or "
            "shorter ones"
        )
    if check_longest is not None and longest is not None:
        check_longest(longest)
    return tasks


def read_rows(path: Path, columns: list[str]) -> list[dict[str, str]]:
    """The complete rows of an existing sweep.csv (a torn last line is dropped)."""
    if not path.exists():
        return []
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            return []
        if header != columns:
            raise ScenarioError(
                f"{path}: columns {header} differ from this sweep's {columns}; "
                "use another --out or delete the file"
            )
        return [
            dict(zip(columns, r, strict=True))
            for r in reader
            if len(r) == len(columns) and r[columns.index("status")] in STATUS_RANK
        ]


def _meta(scenario: Path, overrides: list[str]) -> dict[str, Any]:
    return {
        "scenario": str(scenario.resolve()),
        "scenario_sha256": hashlib.sha256(scenario.read_bytes()).hexdigest(),
        "overrides": list(overrides),
    }


def run_sweep(
    scenario: Path,
    overrides: list[str],
    grids: list[Grid],
    out: Path,
    seeds: int = 1,
    jobs: int = 1,
    executor: Executor = LOCAL,
    map_axes: tuple[str, ...] = (),
    progress: bool = True,
    check_longest: Callable[[Scenario], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) a sweep into ``out``; returns counts. KeyboardInterrupt propagates
    after the finished rows are safely on disk. ``check_longest``: as :func:`plan`'s."""
    tasks = plan(scenario, overrides, grids, seeds, check_longest)
    columns = [*(g.key for g in grids), *RESULT_COLUMNS]
    out.mkdir(parents=True, exist_ok=True)
    meta_path, csv_path = out / "sweep.json", out / "sweep.csv"
    meta = _meta(scenario, overrides)
    if meta_path.exists() and csv_path.exists():
        old = json.loads(meta_path.read_text())
        if {k: old.get(k) for k in meta} != meta:
            raise ScenarioError(
                f"{out}: holds a sweep of another scenario or other --set values; "
                "use another --out or delete it"
            )
    rows = read_rows(csv_path, columns)
    meta_path.write_text(json.dumps({**meta, "grid": [g.__dict__ for g in grids]}, indent=2))
    done = {_row_key(r, grids) for r in rows}
    todo = [t for t in tasks if t.row_key not in done]
    skipped = len(tasks) - len(todo)
    _rewrite(csv_path, columns, rows)  # drops a torn last line before appending
    bar = Progress(len(tasks), skipped, enabled=progress)
    with open(csv_path, "a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)

        def record(row: dict[str, Any]) -> None:
            writer.writerow(row)
            f.flush()
            os.fsync(f.fileno())
            rows.append({k: str(v) for k, v in row.items()})
            bar.advance()

        run_tasks(executor, todo, jobs, record)
    bar.finish()
    from wavebed.research.sweep_map import write_map

    current = {t.row_key for t in tasks}
    in_grid = [r for r in rows if _row_key(r, grids) in current]
    write_map(out / "map.png", scenario, overrides, grids, in_grid, map_axes)
    return {"runs": len(tasks), "skipped": skipped, "ran": len(todo), "rows": in_grid}


def _row_key(row: dict[str, str], grids: list[Grid]) -> tuple[str, ...]:
    return (*(row[g.key] for g in grids), row["seed"])


def _rewrite(path: Path, columns: list[str], rows: list[dict[str, str]]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
