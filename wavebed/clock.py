"""Wall-clock ticks for real-time mode: tick k is due at epoch + k·dt.

The epoch is agreed in wall time (``time.time()``, shared by every process
on a host) and mapped once onto ``time.perf_counter()`` for the waits. A
wait sleeps until shortly before the deadline and spins the rest, which
holds 1 kHz ticks to a few tens of µs on an idle core.
"""

from __future__ import annotations

import time

SPIN_S = 300e-6  # spin (do not sleep) for the last 300 µs before a deadline


class TickClock:
    """Ports: ``wait(k)`` blocks until tick k is due; returns its lateness (s)."""

    def __init__(self, epoch_wall: float, dt: float):
        self.dt = dt
        self.epoch = time.perf_counter() + (epoch_wall - time.time())

    def deadline(self, tick: int) -> float:
        return self.epoch + tick * self.dt

    def wait(self, tick: int) -> float:
        due = self.epoch + tick * self.dt
        now = time.perf_counter()
        if due - now > SPIN_S:
            time.sleep(due - now - SPIN_S)
        while (now := time.perf_counter()) < due:
            pass
        return now - due

    def now_tick(self) -> float:
        """The current time in ticks (fractional) since the epoch."""
        return (time.perf_counter() - self.epoch) / self.dt
