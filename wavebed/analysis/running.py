"""Signals that need the past of a run, carried from one chunk to the next
(docs/ARCHITECTURE.md "Streamed signals").

The running sums of the port energies and of the energy in flight, and the
samples still in flight: the same additions in the same order as one
``np.cumsum`` over the whole run, so the bits do not depend on the chunk size.
:mod:`wavebed.analysis.metrics` runs the same objects over a run held whole
(one chunk), :mod:`wavebed.analysis.stream` over a streamed run's chunks: one
mechanism for both. The summary's numbers: :mod:`wavebed.analysis.run_totals`.
"""

from __future__ import annotations

import numpy as np

from netem.packet_log import TickLog


def running_sum(carry: float, values: np.ndarray, first: bool) -> np.ndarray:
    """``np.cumsum`` continued from ``carry`` (the sum of the rows before):
    sequential additions, as one cumsum over the whole run would do them."""
    if first:
        return np.cumsum(values)
    return np.cumsum(np.concatenate(([carry], values)))[1:]


class InFlight:
    """½·dt·Σ|x_s|² (J) over samples sent at s ≤ k and not yet delivered at k.

    A sample's energy leaves at its first delivered copy's release tick; a
    lost one's at its undelayed release tick (the channel dissipates it
    then). NaN from the first sample the link never saw on (its fate is
    unknown). ``step`` takes the waves sent in the rows [first, first + rows)
    and the link's decisions for them; departures beyond the chunk wait.
    """

    def __init__(self, dt: float):
        self.dt = dt
        self.held = 0.0
        self.unseen = False
        self.leave_ticks = np.empty(0, dtype=np.int64)
        self.leave_energy = np.empty(0)

    def step(self, first: int, sent: np.ndarray, log: TickLog) -> np.ndarray:
        rows = sent.shape[0]
        energy = 0.5 * self.dt * np.sum(np.square(sent), axis=1)
        change = energy.copy()
        release = log.first_release()
        leaves = np.where(release >= 0, release, log.undelayed)
        seen = leaves >= 0
        ticks = np.concatenate((self.leave_ticks, leaves[seen]))
        values = np.concatenate((self.leave_energy, -energy[seen]))
        now = ticks < first + rows
        np.add.at(change, ticks[now] - first, values[now])
        self.leave_ticks, self.leave_energy = ticks[~now], values[~now]
        held = running_sum(self.held, change, first == 0)
        if rows:
            self.held = float(held[-1])
        if self.unseen:
            held[:] = np.nan
        elif not seen.all():
            held[int(np.argmin(seen)) :] = np.nan
            self.unseen = True
        return held


class RunningSum:
    """``factor · cumsum(values)`` over the whole run, chunk after chunk."""

    def __init__(self, factor: float):
        self.factor, self.carry, self.first = factor, 0.0, True

    def step(self, values: np.ndarray) -> np.ndarray:
        total = running_sum(self.carry, values, self.first)
        if values.size:
            self.carry, self.first = float(total[-1]), False
        return self.factor * total
