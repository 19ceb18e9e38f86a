"""What a receiver does on a tick that brought no new wave sample.

- ``zero``: take the wave as zero (passive: a zero incoming wave leaves the
  port a pure damper b).
- ``hold``: keep the last sample, as the paper's transmission equations
  (5)/(21)/(25) read literally; not passive in general (a hold re-uses wave
  energy that was sent once).
- ``passive_hold``: hold the last sample h scaled by α ∈ [0, 1], the largest
  that meets two energy bounds:
  * the port bound of ROS_rPBC's EdgeFlex reconstruction — never more energy
    in than the wave the port sends back on that tick, |α·h|² ≤ |out(α·h)|²
    (solved exactly: out is affine in its input by (4));
  * the channel bound — the receiver never takes out more wave energy than
    was delivered to it: α²·½|h|² ≤ budget, where the budget is the energy
    of delivered samples that were never used (superseded in the playout
    buffer) less what holds already spent. With it, the channel's energy
    balance (wavebed.analysis.metrics.channel_energy_balance) never goes negative.

A :class:`LossPolicy` is one port's policy and its state (the budget); pure, no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from wavebed.core.scattering import dot


class LossPolicy:
    """Ports: ``feed(unused_energy)`` each tick; ``wave(held, out_of)`` on a
    tick without a new sample → the incoming wave to use."""

    def __init__(self, policy: str):
        self.policy = policy
        self.budget = 0.0  # ½|x|² units (W·tick), like the samples' energies

    def feed(self, unused_energy: float) -> None:
        """Energy of samples delivered this tick but superseded unused (a
        non-finite one, from a NaN/inf sample, brings none)."""
        if math.isfinite(unused_energy):
            self.budget += unused_energy

    def wave(self, held: np.ndarray, out_of: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        if self.policy == "zero":
            return np.zeros_like(held)
        if self.policy == "hold":
            return held
        energy = 0.5 * dot(held, held)
        alpha = port_scale(held, out_of)
        if energy > 0.0:
            alpha = min(alpha, math.sqrt(self.budget / energy))
        self.budget = max(0.0, self.budget - alpha * alpha * energy)
        return alpha * held


def port_scale(held: np.ndarray, out_of: Callable[[np.ndarray], np.ndarray]) -> float:
    """Largest α in [0, 1] with f(α) = |α·u + c|² − α²|h|² ≥ 0, where
    out(α·h) = α·u + c (f(0) = |c|² ≥ 0)."""
    c = out_of(np.zeros_like(held))
    u = out_of(held) - c
    a = dot(u, u) - dot(held, held)
    b = 2.0 * dot(u, c)
    cc = dot(c, c)
    if a + b + cc >= 0.0:  # f(1) ≥ 0: holding as is gives away no energy
        return 1.0
    # f(0) ≥ 0 > f(1): the root in (0, 1), in the cancellation-free form
    s = math.sqrt(max(b * b - 4.0 * a * cc, 0.0))
    root = 2.0 * cc / (s - b) if b <= 0.0 else (b + s) / (-2.0 * a)
    return max(0.0, min(1.0, root))
