"""What a receiver does on a tick that brought no new wave sample.

- ``zero``: take the wave as zero (passive: a zero incoming wave leaves the
  port a pure damper b).
- ``hold``: keep the last sample, as the paper's transmission equations
  (5)/(21)/(25) read literally; not passive in general (a hold repeats wave
  energy that was sent once).
- ``passive_hold``: hold, but never with more energy than the wave the port
  itself sends back: with ``out`` the wave this port would emit when fed the
  held sample, use the held sample if |out|² > |held|², else the held sample's
  signs with |out| as magnitudes (the rule of ROS_rPBC's EdgeFlex
  reconstruction).

``reconstruct(policy, held, out_of)``: ``out_of(w)`` is the port's outgoing
wave for incoming ``w`` (a pure function of the port's current state).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def reconstruct(
    policy: str, held: np.ndarray, out_of: Callable[[np.ndarray], np.ndarray]
) -> np.ndarray:
    """The incoming wave to use on a tick without a new sample."""
    if policy == "zero":
        return np.zeros_like(held)
    if policy == "hold":
        return held
    out = out_of(held)
    if float(out @ out) > float(held @ held):
        return held
    return np.where(held > 0, 1.0, -1.0) * np.abs(out)
