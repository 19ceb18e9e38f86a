"""Blocks of a user's own that fail mid-run (the loop's error path, tests/inprocess).

Each passes the block contract checker at load (it checks 64 ticks) and fails
at tick :data:`TICK`: :class:`RaisesMidRun` raises, :class:`WidensMidRun`
returns a sent vector one float wider than its ports declare.
"""

from __future__ import annotations

import numpy as np

from examples.pd_wave import PDWaveController
from wavebed.core.ports import Output, Sample

TICK = 501
MESSAGE = "the force sensor went away"


class RaisesMidRun(PDWaveController):
    """PDWaveController that raises RuntimeError(MESSAGE) at tick TICK."""

    def step(self, tick: int, received: Sample) -> Output:
        if tick == TICK:
            raise RuntimeError(MESSAGE)
        return super().step(tick, received)


class WidensMidRun(PDWaveController):
    """PDWaveController whose sent vector has one float more from tick TICK on."""

    def step(self, tick: int, received: Sample) -> Output:
        out = super().step(tick, received)
        if tick >= TICK:
            return Output(np.append(out.sent, 0.0), out.signals)
        return out


class RaisesMidRunReference:
    """A reference q_d(t) = controller.qd that raises RuntimeError(MESSAGE) at tick TICK
    (a time the reference checker's 64 samples of a 2 s run do not hit)."""

    def __init__(self, resolved):
        self.qd, self.dt = np.array(resolved.qd, dtype=float), resolved.scenario.dt

    def at(self, t: float) -> np.ndarray:
        if round(t / self.dt) == TICK:
            raise RuntimeError(MESSAGE)
        return self.qd.copy()
