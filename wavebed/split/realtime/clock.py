"""Wall-clock ticks for real-time mode: tick k is due at epoch + k·dt.

The epoch is agreed in wall time (``time.time()``, shared by every process
on a host) and mapped once onto ``time.perf_counter()`` for the waits. A
wait sleeps until ``spin`` s before the deadline and spins the rest, which
holds 1 kHz ticks to a few tens of µs on an idle core. The spin is a
parameter (``--spin``): under SCHED_FIFO a sleeping wake-up is already
precise, and spinning processes at real-time priority take the cores from
everything else (wavebed.split.realtime.scheduling, docs/ARCHITECTURE.md "The three modes").
"""

from __future__ import annotations

import contextlib
import gc
import time
from collections.abc import Iterator

# default: spin (do not sleep) for the last 50 µs before a deadline. Measured on the
# 2-core VM, 12 s real-time fig9 runs alternated (docs/decisions/0004-margin-rule.md): node p99
# lateness 0.1 µs for 50 µs as for 100 µs (and 8–10 µs for 100 as for 300 µs before the proxy woke
# once a tick), 4–5 % of a core less per side: what fits a side in Docker's real-time budget
SPIN_S = 50e-6


class TickClock:
    """Ports: ``wait(k)`` blocks until tick k is due, returns its lateness (s);
    ``now_tick()`` the current (fractional) tick, for the receivers' sanity checks.

    epoch_wall: wall time (s, ``time.time()``) of tick 0; dt: tick period (s);
    spin: s before each deadline to stop sleeping and spin (0: sleep only).
    """

    def __init__(self, epoch_wall: float, dt: float, spin: float = SPIN_S):
        self.dt = dt
        self.spin = spin
        self.epoch = time.perf_counter() + (epoch_wall - time.time())

    def wait(self, tick: int) -> float:
        due = self.epoch + tick * self.dt
        now = time.perf_counter()
        if due - now > self.spin:
            time.sleep(due - now - self.spin)
        while (now := time.perf_counter()) < due:
            pass
        return now - due

    def now_tick(self) -> float:
        """The current time in ticks (fractional) since the epoch."""
        return (time.perf_counter() - self.epoch) / self.dt


@contextlib.contextmanager
def no_gc_pauses() -> Iterator[None]:
    """Real-time loops: no cyclic garbage collection (a gen-2 pass can stall
    a tick for milliseconds). The loops make no reference cycles; reference
    counting still frees every array at once."""
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.enable()
        gc.unfreeze()
