"""The scattering transformation (4), the one place it is written down.

For a power pair (τ, q̇) and wave impedance b > 0:
    v = (τ + b·q̇)/√(2b),   z = (τ − b·q̇)/√(2b),
so that ½(|v|² − |z|²) = τᵀq̇ (the power identity), and, given the incoming
wave z and the velocity, τ = √(2b)·z + b·q̇.

The two ends a tick computes are compiled functions over n joints
(``@njit(cache=True)``, no fastmath: each + − × ÷ is the IEEE operation
written, in the written order): :func:`velocity_end` (the robot's end, which
knows q̇) and :func:`affine_end` (the controller's, whose effort is affine in
its flow, y = K1·u + w). The robot and controller ticks call them from
compiled code (robot_side/tick.py, controller_side/tick.py), and
:class:`WaveImpedance` from Python: one implementation. Analysis calls
:func:`wave_power`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


class WaveImpedance:
    """b (N·m·s/rad) and √(2b), the constants of (4)."""

    __slots__ = ("b", "root")

    def __init__(self, b: float):
        self.b, self.root = b, math.sqrt(2.0 * b)

    def waves(self, tau: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, z) of (4) from a power pair (τ, q̇)."""
        s, b = self.root, self.b
        return (tau + b * qdot) / s, (tau - b * qdot) / s

    def power_pair(self, v: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(τ, q̇) from the two waves: the inverse of :meth:`waves`."""
        s = self.root
        return (v + z) * (s / 2.0), (v - z) / s

    def returned_wave(self, tau: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """z = (τ − b·q̇)/√(2b): the wave a port sends back, (4)."""
        return (tau - self.b * qdot) / self.root

    def velocity_end(self, z: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The end that imposes q̇ (the robot): from the incoming z and q̇,
        τ = √(2b)·z + b·q̇ and v = (τ + b·q̇)/√(2b) = z + √(2b)·q̇."""
        tau, v = np.empty(len(z)), np.empty(len(z))
        velocity_end(self.root, self.b, z, qdot, tau, v)
        return tau, v

    def affine_gain(self, K1: np.ndarray) -> np.ndarray:
        """1/(K1 + b), per joint: the constant of :meth:`affine_end`."""
        return 1.0 / (K1 + self.b)

    def affine_end(
        self, v: np.ndarray, w: np.ndarray, K1: np.ndarray, inv_gain: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The end whose effort is y = K1·u + w (controllers (3), (24)): from the
        incoming v = (y + b·u)/√(2b), u = (√(2b)·v − w)/(K1 + b), y = K1·u + w,
        and the wave sent back z = (y − b·u)/√(2b). ``inv_gain``: 1/(K1 + b)."""
        u, y, z = np.empty(len(v)), np.empty(len(v)), np.empty(len(v))
        affine_end(self.root, self.b, v, w, K1, inv_gain, u, y, z)
        return u, y, z


@njit(cache=True)
def velocity_end(root, b, z, qdot, tau, v):
    """The robot's end of (4), into ``tau`` and ``v``: τ = √(2b)·z + b·q̇ (N·m) and
    v = z + √(2b)·q̇ from the incoming z and q̇ (rad/s); ``root`` = √(2b)."""
    for i in range(z.shape[0]):
        tau[i] = root * z[i] + b * qdot[i]
        v[i] = z[i] + root * qdot[i]


@njit(cache=True)
def affine_end(root, b, v, w, K1, inv_gain, u, y, z):
    """The end whose effort is y = K1·u + w (controllers (3), (24)), into u, y, z: from
    the incoming v, u = (√(2b)·v − w)/(K1 + b) (rad/s), y = K1·u + w (N·m), and the wave
    sent back z = (y − b·u)/√(2b). ``inv_gain``: 1/(K1 + b) per joint."""
    for i in range(v.shape[0]):
        ui = (root * v[i] - w[i]) * inv_gain[i]
        yi = K1[i] * ui + w[i]
        u[i], y[i], z[i] = ui, yi, (yi - b * ui) / root


def waves(tau: np.ndarray, qdot: np.ndarray, b: float) -> tuple[np.ndarray, np.ndarray]:
    """(v, z) of (4) from a power pair (τ, q̇)."""
    return WaveImpedance(b).waves(tau, qdot)


def power_pair(v: np.ndarray, z: np.ndarray, b: float) -> tuple[np.ndarray, np.ndarray]:
    """(τ, q̇) from the two waves: the inverse of :func:`waves`."""
    return WaveImpedance(b).power_pair(v, z)


@njit(cache=True)
def dot(a, b):
    """aᵀb of two short vectors (the first ``len(a)`` of ``b``), summed left to right.

    Not ``a @ b``: numpy hands 1-D float products to BLAS, whose kernel (and
    with it the order of the sum, so the last bit) depends on the CPU; the
    same scenario must give the same bits on every machine (docs/ARCHITECTURE.md "Determinism").
    """
    total = 0.0
    for i in range(a.shape[0]):
        total += a[i] * b[i]
    return total


def wave_power(v: np.ndarray, z: np.ndarray) -> np.ndarray:
    """½(|v|² − |z|²) along the last axis: the power into a port, W (per wave sample)."""
    return 0.5 * np.sum(np.square(v) - np.square(z), axis=-1)
