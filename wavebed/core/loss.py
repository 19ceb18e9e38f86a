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

The arithmetic is compiled (``@njit(cache=True)``, no fastmath): :func:`feed` and
:func:`reconstruct` take the budget as a 1-element array, and the port's
returned wave for a zero and for the held input (``out(0)``, ``out(h)``), which
the caller computes with its own wave end; the robot and controller ticks call
them from compiled code, :class:`LossPolicy` (the per-port state, for
Python blocks) from Python.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

from wavebed.core.scattering import dot

POLICIES = {"zero": 0, "hold": 1, "passive_hold": 2}  # the compiled code's codes
ZERO, HOLD, PASSIVE_HOLD = 0, 1, 2


class LossPolicy:
    """Ports: ``feed(unused_energy)`` each tick; ``wave(held, out_of)`` on a
    tick without a new sample → the incoming wave to use (``out_of(x)``: the
    wave the port sends back for the incoming x)."""

    def __init__(self, policy: str):
        self.policy = policy
        self.code = POLICIES[policy]
        self.state = np.zeros(1)  # the budget, ½|x|² units (W·tick), like the samples' energies

    @property
    def budget(self) -> float:
        return float(self.state[0])

    def feed(self, unused_energy: float) -> None:
        """Energy of samples delivered this tick but superseded unused (a
        non-finite one, from a NaN/inf sample, brings none)."""
        feed(self.state, unused_energy)

    def wave(self, held: np.ndarray, out_of: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        if self.code == ZERO:
            return np.zeros_like(held)
        if self.code == HOLD:
            return held
        out = np.empty(len(held))
        zero, full = out_of(np.zeros_like(held)), out_of(held)
        reconstruct(self.code, self.state, held, zero, full, out)
        return out


@njit(cache=True)
def feed(budget, unused_energy):
    """budget[0] += the unused energy, when it is finite."""
    if math.isfinite(unused_energy):
        budget[0] += unused_energy


@njit(cache=True)
def reconstruct(policy, budget, held, out_zero, out_held, out):
    """The incoming wave to use on a stale tick into ``out`` (the module's policies);
    ``out_zero``/``out_held``: the port's returned wave for 0 and for ``held``
    (passive_hold only)."""
    n = held.shape[0]
    if policy == ZERO:
        out[:] = 0.0
        return
    if policy == HOLD:
        out[:] = held
        return
    energy = 0.5 * dot(held, held)
    alpha = port_scale(held, out_zero, out_held)
    if energy > 0.0:
        alpha = _min(alpha, math.sqrt(budget[0] / energy))
    budget[0] = _max(0.0, budget[0] - alpha * alpha * energy)
    for i in range(n):
        out[i] = alpha * held[i]


@njit(cache=True)
def port_scale(held, c, out_held):
    """Largest α in [0, 1] with f(α) = |α·u + c|² − α²|h|² ≥ 0, where
    out(α·h) = α·u + c (c = out(0), so f(0) = |c|² ≥ 0)."""
    u = out_held - c
    a = dot(u, u) - dot(held, held)
    b = 2.0 * dot(u, c)
    cc = dot(c, c)
    if a + b + cc >= 0.0:  # f(1) ≥ 0: holding as is gives away no energy
        return 1.0
    # f(0) ≥ 0 > f(1): the root in (0, 1), in the cancellation-free form
    s = math.sqrt(_max(b * b - 4.0 * a * cc, 0.0))
    root = 2.0 * cc / (s - b) if b <= 0.0 else (b + s) / (-2.0 * a)
    return _max(0.0, _min(1.0, root))


@njit(cache=True)
def _min(a, b):
    """Python's min(a, b) for floats: ``a`` unless ``b`` is smaller (NaN: ``a``)."""
    return b if b < a else a


@njit(cache=True)
def _max(a, b):
    """Python's max(a, b) for floats: ``a`` unless ``b`` is larger (NaN: ``a``)."""
    return b if b > a else a
