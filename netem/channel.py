"""An in-process channel: the proxy's release rule plus the receiver's buffer.

The split-process proxy stamps each sample with ``ReleaseSchedule`` and the
receiving node keeps a ``PlayoutBuffer``; in one process both halves sit
here, so every mode shares the same two mechanisms.
"""

from __future__ import annotations

import numpy as np

from netem.delay import DelayModel
from netem.release import ReleaseSchedule
from wavebed.playout import PlayoutBuffer


class Channel:
    """Ports: send(tick, payload); receive(tick) → payload in use at that tick."""

    def __init__(self, delay: DelayModel, dt: float, width: int):
        self.schedule = ReleaseSchedule(delay, dt)
        self.buffer = PlayoutBuffer(width)
        self.dt = dt

    def send(self, tick: int, payload: np.ndarray) -> None:
        """Hand ``payload`` over: the sender must not change it afterwards
        (the blocks return a fresh array every tick)."""
        self.buffer.push(self.schedule.release_tick(tick), tick, payload)

    def receive(self, tick: int) -> np.ndarray:
        return self.buffer.take(tick)
