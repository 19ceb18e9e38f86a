"""The release-time rule (docs/ARCHITECTURE.md "Time and delay"): from a delay T(t) to a tick per
sample.

A sample sent at tick s is released at the first tick r ≥ s + 1 with
r − T(r)/dt ≥ s: the delay is a function of the receive time, and every
channel adds at least one tick (a sample is never used in the tick it was
sent, which also makes the closed loop causal in virtual time). While
Ṫ < 1 the fixed point is unique and release(s) is strictly what the paper's
`x(t − T(t))` asks for; it is non-decreasing in s for any bounded T.
"""

from __future__ import annotations

import math

import numpy as np

from netem.delay import DelayModel

# Tolerance, in ticks, on r − T(r)/dt ≥ s: T/dt is rarely an exact float
# (0.3/0.001 = 299.99999999999994), and a delay of 300 ticks must stay 300.
TICK_TOLERANCE = 1e-6
# ``over`` may differ from the scalar T(t) in the last bits (np.sin vs math.sin):
# a tick whose r − T/dt is this close to a threshold s − tolerance is redone exactly.
NEAR_THRESHOLD = 1e-7


class ReleaseSchedule:
    """Release ticks for one channel. Port: send tick s (int) → release tick r."""

    def __init__(self, delay: DelayModel, dt: float):
        self.delay = delay
        self.dt = dt
        self._last_send = -1
        self._last_release = 1

    def release_tick(self, send_tick: int) -> int:
        """First tick r ≥ s + 1 with r − T(r·dt)/dt ≥ s (amortised O(1) in send order)."""
        s = send_tick
        r = self._last_release if s >= self._last_send else s + 1
        r = max(r, s + 1)
        dt, delay = self.dt, self.delay
        while r - delay(r * dt) / dt < s - TICK_TOLERANCE:
            r += 1
        self._last_send, self._last_release = s, r
        return r

    @property
    def max_ticks(self) -> int:
        """Upper bound on release − send, in ticks."""
        return max(1, math.ceil(self.delay.max_delay / self.dt - TICK_TOLERANCE))

    def release_ticks(self, sends: int, start: int = 0) -> np.ndarray:
        """``release_tick(s)`` for s = start … start + sends − 1 in order, at once.

        With g(r) = r − T(r·dt)/dt non-decreasing (Ṫ ≤ 1, every paper delay),
        release(s) = max(s + 1, first r with g(r) ≥ s − tolerance, the last
        release so far): one ``searchsorted``. g comes from ``delay.over``;
        where it lies within NEAR_THRESHOLD of a threshold it is recomputed
        with the scalar T(t), so every decision is the scalar one's. Where g
        is not monotone over the window the scalar loop runs. Windows must
        come in send order (the schedule carries its state across them, as
        ``release_tick`` does); equal to the per-send path bit for bit
        (tests/netem/test_release.py).
        """
        if sends <= 0:
            return np.zeros(0, dtype=np.int64)
        dt, delay = self.dt, self.delay
        r = np.arange(start, start + sends + self.max_ticks + 2)
        g = r - delay.over(r * dt) / dt
        shifted = g + TICK_TOLERANCE
        near = np.flatnonzero(np.abs(shifted - np.round(shifted)) < NEAR_THRESHOLD)
        g[near] = [int(r[i]) - delay(int(r[i]) * dt) / dt for i in near]
        s = np.arange(start, start + sends)
        if not bool(np.all(np.diff(g) >= 0.0)):
            return np.array([self.release_tick(k) for k in s.tolist()], dtype=np.int64)
        first = np.searchsorted(g, s - TICK_TOLERANCE, side="left") + start
        lowest = self._last_release if start >= self._last_send else 0
        out = np.maximum(np.maximum(first, s + 1), lowest).astype(np.int64)
        self._last_send, self._last_release = start + sends - 1, int(out[-1])
        return out
