"""The robot's end of the channel: scattering (4) (wavebed.core.scattering.velocity_end,
compiled; the robot tick calls it too) and the external push τe."""

from __future__ import annotations

import numpy as np

from wavebed.core.scattering import WaveImpedance


class RobotWaveEnd:
    """Robot end of the scattering transformation (4).

    Ports: in z1 (received wave, already scaled by d2 of (21)), q̇ (rad/s);
    out τs = √(2b)·z1 + b·q̇ (N·m) and v1 = (τs + b·q̇)/√(2b) = z1 + √(2b)·q̇.
    """

    def __init__(self, b: float):
        self.impedance = WaveImpedance(b)

    def step(self, z1: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(τs, v1) for this tick."""
        return self.impedance.velocity_end(z1, qdot)


class ExternalTorque:
    """τe: a rectangular push on ticks [start, start + duration) (N·m per joint)."""

    def __init__(self, torque: np.ndarray, start: float, duration: float, dt: float):
        self.first = int(round(start / dt))
        self.last = int(round((start + duration) / dt))
        self.push = np.ascontiguousarray(torque, dtype=float)
        self.active = bool(np.any(self.push)) and self.last > self.first

    def applies(self, tick: int) -> bool:
        return self.active and self.first <= tick < self.last
