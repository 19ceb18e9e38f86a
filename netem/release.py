"""The release-time rule (DESIGN §3): from a delay T(t) to a tick per sample.

A sample sent at tick s is released at the first tick r ≥ s + 1 with
r − T(r)/dt ≥ s: the delay is a function of the receive time, and every
channel adds at least one tick (a sample is never used in the tick it was
sent, which also makes the closed loop causal in virtual time). While
Ṫ < 1 the fixed point is unique and release(s) is strictly what the paper's
`x(t − T(t))` asks for; it is non-decreasing in s for any bounded T.
"""

from __future__ import annotations

import math

from netem.delay import DelayModel

# Tolerance, in ticks, on r − T(r)/dt ≥ s: T/dt is rarely an exact float
# (0.3/0.001 = 299.99999999999994), and a delay of 300 ticks must stay 300.
TICK_TOLERANCE = 1e-6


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
