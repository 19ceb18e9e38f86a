"""The controller's end of the channel, scattering (4) solved with y_c = K1·u_c + w.

From the received v2 = (yc + b·uc)/√(2b) and yc = K1·uc + w:
    uc = (√(2b)·v2 − w)/(K1 + b),  yc = K1·uc + w,  z2 = (yc − b·uc)/√(2b)
(wavebed.core.scattering.affine_end, compiled; the controller tick calls it too).
"""

from __future__ import annotations

import numpy as np

from wavebed.core.scattering import WaveImpedance


class ControllerWaveEnd:
    """Ports: in v2 (received wave, already scaled by d1 of (21)), w (N·m);
    out uc (rad/s), yc (N·m), z2 (wave sent back)."""

    def __init__(self, b: float, K1: np.ndarray):
        self.impedance, self.K1 = WaveImpedance(b), np.ascontiguousarray(K1, dtype=float)
        self.inv_gain = self.impedance.affine_gain(self.K1)

    def step(self, v2: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(uc, yc, z2) for this tick."""
        return self.impedance.affine_end(v2, w, self.K1, self.inv_gain)
