"""The controller's end of the channel, scattering (4) solved with y_c = K1·u_c + w.

From the received v2 = (yc + b·uc)/√(2b) and yc = K1·uc + w:
    uc = (√(2b)·v2 − w)/(K1 + b),  yc = K1·uc + w,  z2 = (yc − b·uc)/√(2b).
"""

from __future__ import annotations

import math

import numpy as np


class ControllerWaveEnd:
    """Ports: in v2 (received wave, already scaled by d1 of (21)), w (N·m);
    out uc (rad/s), yc (N·m), z2 (wave sent back)."""

    def __init__(self, b: float, K1: np.ndarray):
        self.b, self.root, self.K1 = b, math.sqrt(2.0 * b), K1
        self.inv_gain = 1.0 / (K1 + b)

    def step(self, v2: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(uc, yc, z2) for this tick."""
        uc = (self.root * v2 - w) * self.inv_gain
        yc = self.K1 * uc + w
        return uc, yc, (yc - self.b * uc) / self.root
