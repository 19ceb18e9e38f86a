"""The robot's end of the channel: scattering (4) or direct transmission.

Both blocks write into preallocated arrays (no per-tick allocation).
"""

from __future__ import annotations

import math

import numpy as np


class RobotWaveEnd:
    """Robot end of the scattering transformation (4).

    Ports: in z1 (received wave, already scaled by d2 of (21)), q̇ (rad/s);
    out τs = √(2b)·z1 + b·q̇ (N·m) and v1 = (τs + b·q̇)/√(2b) = z1 + √(2b)·q̇.
    """

    def __init__(self, b: float, nv: int):
        self.b, self.root = b, math.sqrt(2.0 * b)
        self.tau_s = np.zeros(nv)
        self.v1 = np.zeros(nv)

    def step(self, z1: np.ndarray, qdot: np.ndarray) -> None:
        np.multiply(qdot, self.b, out=self.tau_s)
        self.tau_s += self.root * z1  # τs = √(2b) z1 + b q̇
        np.multiply(qdot, self.b, out=self.v1)
        self.v1 += self.tau_s
        self.v1 /= self.root  # v1 = (τs + b q̇)/√(2b)


class DirectRobotEnd:
    """Direct transmission (Sec. III): τs(t) = yc(t − T2); the robot sends q̇.

    Ports: in yc (received, N·m); out τs (N·m).
    """

    def __init__(self, nv: int):
        self.tau_s = np.zeros(nv)

    def step(self, yc: np.ndarray) -> None:
        np.copyto(self.tau_s, yc)


class ExternalTorque:
    """τe: a rectangular push on ticks [start, start + duration) (N·m per joint)."""

    def __init__(self, torque: np.ndarray, start: float, duration: float, dt: float):
        self.first = int(round(start / dt))
        self.last = int(round((start + duration) / dt))
        self.push = np.asarray(torque, dtype=float)
        self.zero = np.zeros_like(self.push)
        self.active = bool(np.any(self.push)) and self.last > self.first

    def at(self, tick: int) -> np.ndarray:
        return self.push if self.first <= tick < self.last else self.zero
