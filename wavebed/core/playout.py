"""The receiver's playout buffer: newest released sample wins (docs/ARCHITECTURE.md "Time and
delay").

Samples arrive stamped with their send tick and release tick, in any order.
At tick t the buffer hands out the newest sample whose release tick ≤ t. A
sample that is released but older than the one already in use is dropped
(counted), so reordering never moves a signal backwards. Before anything
has been released the output is zeros (signals are zero for t < 0).
"""

from __future__ import annotations

import heapq

import numpy as np

from wavebed.core.effective_delay import effective_delay
from wavebed.core.ports import Sample
from wavebed.core.scattering import dot


class PlayoutBuffer:
    """Ports: push(release_tick, send_tick, payload); take(t) → the Sample in use.

    The Sample of ``take(t)``: the newest payload released at or before t, its
    send tick (−1 before any), whether it is newer than the one the previous
    ``take`` handed out (``fresh``: the receiver's loss policy and watchdog act
    on ticks that are not), and ``unused_energy``, ½|x|² of the first
    ``wave_width`` values of every sample this ``take`` released but
    superseded by a newer one (delivered, never used: the budget of a passive
    hold, wavebed/core/loss.py). ``send_tick`` stays readable between takes.
    """

    def __init__(self, width: int, wave_width: int = 0):
        self.value = np.zeros(width)
        self.send_tick = -1
        self.stale_dropped = 0
        self.wave_width = wave_width
        self._pending: list[tuple[int, int, int, np.ndarray]] = []
        self._pushed = 0  # tie-breaker: a duplicate (release, send) never compares payloads

    def push(self, release_tick: int, send_tick: int, payload: np.ndarray) -> None:
        """Hold a sample until its release tick. The buffer keeps ``payload``."""
        heapq.heappush(self._pending, (release_tick, send_tick, self._pushed, payload))
        self._pushed += 1

    def take(self, tick: int) -> Sample:
        """The newest sample released at or before ``tick`` (held in place)."""
        pending, before = self._pending, self.send_tick
        unused = 0.0
        while pending and pending[0][0] <= tick:
            _, send_tick, _, payload = heapq.heappop(pending)
            if send_tick > self.send_tick:
                if self.send_tick != before and self.wave_width:  # adopted now, never used
                    wave = self.value[: self.wave_width]
                    unused += 0.5 * dot(wave, wave)
                self.value, self.send_tick = payload, send_tick
            else:
                self.stale_dropped += 1
        return Sample(self.value, self.send_tick != before, unused, self.send_tick)

    def effective_delay(self, tick: int, dt: float) -> float:
        """Age of the sample in use at ``tick``, s; NaN before any (core.run.effective_delay)."""
        return float(effective_delay(np.array([self.send_tick]), dt, first_tick=tick)[0])

    @property
    def pending(self) -> int:
        """Samples received but not yet released."""
        return len(self._pending)
