"""A side node's live Rerun log: its signals, its packet counters, the 3D arm.

The node calls ``poll(node)`` at each I/O edge and ``close(node)`` at the
end; the recorder reads the node's signal log, the send tick of the sample
it used each tick and its counters (entities: :mod:`wavebed.recording.view`).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from wavebed.core.resolved import ResolvedScenario
from wavebed.core.run import effective_delay
from wavebed.recording import columns
from wavebed.recording.columns import arm_ticks
from wavebed.recording.jobs import BACKLOG, GROUP, LATE_S, WINDOW, Jobs
from wavebed.recording.sinks import close, open_stream, send_scalars


class SideRecorder:
    """A side node's live log: ``poll(node)`` at each I/O edge, ``close(node)`` at the end."""

    def __init__(self, rec, role: str, resolved: ResolvedScenario, realtime: bool):
        self.rec, self.role, self.resolved = rec, role, resolved
        self.dt = resolved.scenario.dt
        self.jobs = Jobs(realtime)  # virtual time: send at once; real time: one job per tick
        self.sent = 0
        from wavebed.recording import view

        self.columns = columns  # the entities (no rerun import)
        self.arm = view.send_layout(rec, resolved, live=True) if role == "robot" else None
        zero = {f"/{role}/packets/{k}": np.zeros(1) for k in ("received", "late", "rejected")}
        send_scalars(rec, np.zeros(1), self.dt, zero)  # also warms up the Arrow path

    def poll(self, node) -> None:
        if self.jobs.realtime:  # one job per tick, none in a tick that started late
            if node.lateness[node.log.rows - 1] > LATE_S and len(self.jobs) < BACKLOG:
                return
            if self.jobs:
                self.jobs.run_one()
                return
        if node.log.rows - self.sent >= WINDOW:
            self._queue(node, node.log.rows)
        self.jobs.settle()

    def close(self, node) -> None:
        rows = min(node.log.rows, node.stop_at)
        if rows > self.sent:
            self._queue(node, rows)
        self.jobs.run_all()  # a job may queue more (the arm's sends)
        close(self.rec)

    def _queue(self, node, stop: int) -> None:
        first, self.sent, dt = self.sent, stop, self.dt
        sig = {k: v[first:stop] for k, v in node.log.arrays().items()}
        ticks = np.arange(first, stop)
        effective = effective_delay(node.used[first:stop], dt, first)
        if self.role == "robot":
            sig["T2_effective"] = effective
            cols = self.columns.robot_columns(sig)
        else:
            sig["T1_effective"] = effective
            cols = self.columns.controller_columns(sig, self.resolved)
        items = list(cols.items())
        for i in range(0, len(items), GROUP):
            self.jobs.add(partial(send_scalars, self.rec, ticks, dt, dict(items[i : i + GROUP])))
        stats = node.stats
        counts = {"received": stats.received, "late": stats.late}
        counts["rejected"] = sum(dict(stats.rejected).values())
        counters = {f"/{self.role}/packets/{k}": np.array([v], float) for k, v in counts.items()}
        self.jobs.add(partial(send_scalars, self.rec, ticks[-1:], dt, counters))
        if self.arm is not None:
            at = arm_ticks(first, stop, dt)
            self.jobs.add(partial(self._arm, at, sig["q"][at - first]))

    def _arm(self, ticks: np.ndarray, q: np.ndarray) -> None:
        """Forward kinematics and the column batches (one job); their sends (one job each)."""
        assert self.arm is not None
        batches = self.arm.batches(ticks, self.dt, q)
        self.jobs.add_first(partial(self.rec.send_columns, *b) for b in batches)


def side_recorder(role: str, resolved: ResolvedScenario, options) -> SideRecorder | None:
    """The live log of a side node (``options``: NodeOptions); None when off."""
    rec = open_stream(options.rerun, options.run, options.out / f"{role}.rrd")
    if rec is None:
        return None
    return SideRecorder(rec, role, resolved, options.mode == "realtime")
