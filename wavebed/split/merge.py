"""One result from the two halves of a split run (DESIGN §4).

Each side writes ``<role>.npz`` (its signals and the send tick of the sample
it used each tick) and ``<role>.json`` (its report); the proxy writes
``netem.json``. :func:`merge_if_complete` joins them into the same files as
``wavebed sim``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from wavebed.analysis.results import write_run
from wavebed.core.resolved import resolve
from wavebed.core.run import EndedBy, RawRun, effective_delay
from wavebed.core.scenario import Scenario


def merge_if_complete(out: Path, scenario: Scenario) -> dict[str, Any] | None:
    """When both sides' parts are in ``out``, write the merged run; else None."""
    parts = {role: out / f"{role}.npz" for role in ("robot", "controller")}
    if not all(p.exists() for p in parts.values()):
        return None
    robot, controller = (dict(np.load(p)) for p in parts.values())
    reports = {r: _read_json(out / f"{r}.json") for r in ("robot", "controller", "netem")}
    rows = min(len(robot["q"]), len(controller["uc"]))
    signals = {k: v[:rows] for k, v in {**robot, **controller}.items() if k != "used_send_tick"}
    signals["T1_effective"] = effective_delay(controller["used_send_tick"][:rows], scenario.dt)
    signals["T2_effective"] = effective_delay(robot["used_send_tick"][:rows], scenario.dt)
    ended = [reports[r].get("ended_by", "error") for r in ("robot", "controller")]
    ended_by = EndedBy(next((e for e in ended if e != "finished"), "finished"))
    wall = max(reports[r].get("wall_time_s", 0.0) for r in ("robot", "controller"))
    resolved = resolve(scenario, robot["q"].shape[1])  # the joints the robot logged
    diverged = ended_by == EndedBy.DIVERGED
    raw = RawRun(signals, rows, diverged, wall, ended_by, resolved, split_network(reports))
    return write_run(out, raw, extra={"split": reports})


def split_network(reports: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per channel: the proxy's link counters and the receiver's late count."""
    directions = reports.get("netem", {}).get("directions", {})
    pairs = (("T1", "robot", "controller"), ("T2", "controller", "robot"))
    return {
        channel: {
            **directions.get(f"{sender}->{receiver}", {}),
            "late": reports[receiver].get("packets_late"),
            "stale_dropped": reports[receiver].get("stale_dropped"),
        }
        for channel, sender, receiver in pairs
    }


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
