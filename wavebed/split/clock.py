"""Wall-clock ticks for real-time mode: tick k is due at epoch + k·dt.

The epoch is agreed in wall time (``time.time()``, shared by every process
on a host) and mapped once onto ``time.perf_counter()`` for the waits. A
wait sleeps until shortly before the deadline and spins the rest, which
holds 1 kHz ticks to a few tens of µs on an idle core.
"""

from __future__ import annotations

import contextlib
import gc
import time
from collections.abc import Iterator

SPIN_S = 300e-6  # spin (do not sleep) for the last 300 µs before a deadline


class TickClock:
    """Ports: ``wait(k)`` blocks until tick k is due, returns its lateness (s);
    ``now_tick()`` the current (fractional) tick, for the receivers' sanity checks."""

    def __init__(self, epoch_wall: float, dt: float):
        self.dt = dt
        self.epoch = time.perf_counter() + (epoch_wall - time.time())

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


def raise_priority(niceness: int = -10) -> bool:
    """Real time: run before ordinary processes (needs root or CAP_SYS_NICE;
    without it the node runs at normal priority). True if it took effect."""
    import os

    try:
        os.nice(niceness)
    except (OSError, PermissionError):
        return False
    return True
