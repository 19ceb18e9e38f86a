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
        n = K1.shape[0]
        self.b, self.root, self.K1 = b, math.sqrt(2.0 * b), K1
        self.inv_gain = 1.0 / (K1 + b)
        self.uc, self.yc, self.z2 = np.zeros(n), np.zeros(n), np.zeros(n)

    def step(self, v2: np.ndarray, w: np.ndarray) -> None:
        np.multiply(v2, self.root, out=self.uc)
        self.uc -= w
        self.uc *= self.inv_gain
        np.multiply(self.uc, self.K1, out=self.yc)
        self.yc += w
        np.multiply(self.uc, -self.b, out=self.z2)
        self.z2 += self.yc
        self.z2 /= self.root
