"""One result from the two halves of a split run (DESIGN §4).

Each side writes ``<role>.npz`` (its signals and the send tick of the sample
it used each tick) and ``<role>.json`` (its report); the proxy writes
``netem.json`` and ``netem.npz`` (what its links decided for every packet).
:func:`merge_if_complete` joins them into the same files as ``wavebed sim``.
A side node that merges may end before the proxy has saved: it waits for
the proxy's parts a little (``wait_for_proxy``); without them the energy in
flight is unknown (NaN) and the network counters are missing.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from netem.delay import CHANNELS, scenario_delay
from netem.packet_log import TickLog, read_logs
from robot_side.robots import load_model
from wavebed.analysis.results import write_run
from wavebed.core.run import EndedBy, RawRun, effective_delay
from wavebed.core.scenario import Scenario

PROXY_SAVE_GRACE_S = 2.0  # beyond the longest delay: the proxy forwards, then saves
POLL_S = 0.05


def merge_if_complete(
    out: Path, scenario: Scenario, wait_for_proxy: bool = False
) -> dict[str, Any] | None:
    """When both sides' parts are in ``out``, write the merged run; else None.

    ``wait_for_proxy``: first wait (at most the longest delay + 2 s: the proxy
    still forwards the samples in flight) for the proxy's parts."""
    parts = {role: out / f"{role}.npz" for role in ("robot", "controller")}
    if not all(p.exists() for p in parts.values()):
        return None
    if wait_for_proxy:
        longest = max(scenario_delay(scenario, ch).max_delay for ch in CHANNELS)
        _wait_for(out / "netem.json", longest + PROXY_SAVE_GRACE_S)  # written after netem.npz
    robot, controller = (dict(np.load(p)) for p in parts.values())
    reports = {r: _read_json(out / f"{r}.json") for r in ("robot", "controller", "netem")}
    rows = min(len(robot["q"]), len(controller["uc"]))
    signals = {k: v[:rows] for k, v in {**robot, **controller}.items() if k != "used_send_tick"}
    signals["T1_effective"] = effective_delay(controller["used_send_tick"][:rows], scenario.dt)
    signals["T2_effective"] = effective_delay(robot["used_send_tick"][:rows], scenario.dt)
    for channel, log in read_logs(out / "netem.npz").items():  # none: energy in flight NaN
        signals |= TickLog.of(log, rows).signals(channel)
    ended = [reports[r].get("ended_by", "error") for r in ("robot", "controller")]
    ended_by = EndedBy(next((e for e in ended if e != "finished"), "finished"))
    wall = max(reports[r].get("wall_time_s", 0.0) for r in ("robot", "controller"))
    model = load_model(scenario.robot.urdf)
    raw = RawRun(
        signals, rows, ended_by == "diverged", wall, ended_by, model, split_network(reports)
    )
    return write_run(out, scenario, raw, extra={"split": reports})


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


def _wait_for(path: Path, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not path.exists():
        if time.monotonic() >= deadline:
            return False
        time.sleep(POLL_S)
    return True


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
