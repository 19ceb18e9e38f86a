"""A side's tick lateness over a run of any length, in bounded memory (docs/ARCHITECTURE.md "The
three modes").

The real-time loop adds each tick's lateness (s, ``TickClock.wait``) to a
:class:`TickTiming`: exact counts (ticks, within 0.5 ms, deadline misses) and
maximum, and a histogram of logarithmic bins for the percentiles. A bin spans
a factor of :data:`BIN_RATIO` (0.1 %): a percentile is reported to within
0.1 % of the value numpy would give over every tick (``tests/split``), from
10 ns to 1000 s in ~23 000 bins (184 KB), however long the run.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

LATE_TICK_S = 0.5e-3  # a tick more than 0.5 ms behind its deadline is "late"
FLOOR_S = 1e-8  # lateness at or below this falls in bin 0
BIN_RATIO = 1.001
BINS = math.ceil(math.log(1e3 / FLOOR_S) / math.log(BIN_RATIO)) + 2


class TickTiming:
    """Ports: ``add(lateness_s)`` once per tick; ``report()`` the timing figures (µs)."""

    def __init__(self, dt: float):
        self.dt = dt
        self.counts = [0] * BINS  # a list: one int increment per tick, no numpy call
        self.ticks = self.within = self.misses = 0
        self.worst = -math.inf
        self.loop_cpu_s: float | None = None  # the loop thread's CPU time (its loop sets it)
        self._scale = 1.0 / math.log(BIN_RATIO)

    def add(self, late: float) -> None:
        self.ticks += 1
        if late > self.worst:
            self.worst = late
        if late <= LATE_TICK_S:
            self.within += 1
        if late > self.dt:
            self.misses += 1
        if late <= FLOOR_S:
            self.counts[0] += 1
        else:
            self.counts[min(int(math.log(late / FLOOR_S) * self._scale) + 1, BINS - 1)] += 1

    def percentile(self, q: float) -> float:
        """The q-th percentile (s): the geometric middle of the bin holding it."""
        cumulative = np.cumsum(self.counts)
        rank = min(int(math.ceil(q / 100 * self.ticks)), self.ticks)
        index = int(np.searchsorted(cumulative, max(rank, 1)))
        if index == 0:
            return min(FLOOR_S, self.worst)
        low = FLOOR_S * BIN_RATIO ** (index - 1)
        return min(low * math.sqrt(BIN_RATIO), self.worst)

    def report(self, percentiles: bool = True) -> dict[str, Any]:
        """Tick lateness statistics (µs) and counts of late ticks and deadline misses;
        without ``percentiles`` (a checkpoint inside the tick loop: ~1 ms saved)."""
        if self.ticks == 0:
            return {"ticks": 0}
        quantiles = (
            {
                "lateness_p50_us": self.percentile(50) * 1e6,
                "lateness_p99_us": self.percentile(99) * 1e6,
            }
            if percentiles
            else {}
        )
        return {
            "ticks": self.ticks,
            **quantiles,
            "lateness_max_us": self.worst * 1e6,
            "within_0.5ms_fraction": self.within / self.ticks,
            "deadline_misses": self.misses,
            **loop_cpu(self.loop_cpu_s, self.ticks, self.dt),
        }


def loop_cpu(cpu_s: float | None, ticks: int, dt: float) -> dict[str, float]:
    """A loop thread's CPU time (``time.thread_time()`` over its ``ticks``) per
    tick (µs) and as a share of one core: what the loop draws on a real-time
    budget (Docker, docs/decisions/0006-realtime-budgets.md), its spin included; {} before it is
    known."""
    if cpu_s is None or ticks <= 0:
        return {}
    return {"loop_cpu_us_per_tick": cpu_s / ticks * 1e6, "loop_cpu_share": cpu_s / (ticks * dt)}


def timing_report(lateness: np.ndarray, dt: float) -> dict[str, Any]:
    """The same figures from every tick's lateness at once (``wavebed rtcheck``)."""
    timing = TickTiming(dt)
    for late in np.asarray(lateness, dtype=float)[np.isfinite(lateness)].tolist():
        timing.add(late)
    return timing.report()
