"""The scattering transformation (4), the one place it is written down.

For a power pair (τ, q̇) and wave impedance b > 0:
    v = (τ + b·q̇)/√(2b),   z = (τ − b·q̇)/√(2b),
so that ½(|v|² − |z|²) = τᵀq̇ (the power identity), and, given the incoming
wave z and the velocity, τ = √(2b)·z + b·q̇.

Both wave ends call :class:`WaveImpedance` (robot_side/wave_end.py: the end
that knows q̇; controller_side/wave_end.py: the end whose effort is affine in
its flow, y = K1·u + w), and analysis calls :func:`wave_power`. Each formula
is written in the float operations the run uses, so the bits are the run's.
"""

from __future__ import annotations

import math

import numpy as np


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
        return self.root * z + self.b * qdot, z + self.root * qdot

    def affine_gain(self, K1: np.ndarray) -> np.ndarray:
        """1/(K1 + b), per joint: the constant of :meth:`affine_end`."""
        return 1.0 / (K1 + self.b)

    def affine_end(
        self, v: np.ndarray, w: np.ndarray, K1: np.ndarray, inv_gain: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The end whose effort is y = K1·u + w (controllers (3), (24)): from the
        incoming v = (y + b·u)/√(2b), u = (√(2b)·v − w)/(K1 + b), y = K1·u + w,
        and the wave sent back z = (y − b·u)/√(2b). ``inv_gain``: 1/(K1 + b)."""
        u = (self.root * v - w) * inv_gain
        y = K1 * u + w
        return u, y, self.returned_wave(y, u)


class WaveImpedance3(WaveImpedance):
    """:class:`WaveImpedance`'s two ends for 3 joints in Python floats.

    Each float operation is the one numpy performs element by element, on
    the same operands in the same order, so the bits are those of
    :meth:`WaveImpedance.velocity_end` / :meth:`WaveImpedance.affine_end`
    (tests/core/test_scattering.py; docs/decisions/0002-compiled-tick.md): ~30 ns an
    operation instead of ~0.5 µs for a numpy one on a 3-vector.
    Arguments and results are sequences of 3 floats.
    """

    __slots__ = ()

    def velocity_end3(self, z, qdot) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(τ, v) of :meth:`WaveImpedance.velocity_end`."""
        s, b = self.root, self.b
        z0, z1, z2 = z
        v0, v1, v2 = qdot
        tau = (s * z0 + b * v0, s * z1 + b * v1, s * z2 + b * v2)
        return tau, (z0 + s * v0, z1 + s * v1, z2 + s * v2)

    def affine_end3(self, v, w, K1, inv_gain) -> tuple[tuple[float, ...], ...]:
        """(u, y, z) of :meth:`WaveImpedance.affine_end`."""
        s, b = self.root, self.b
        v0, v1, v2 = v
        w0, w1, w2 = w
        k0, k1, k2 = K1
        g0, g1, g2 = inv_gain
        u0, u1, u2 = (s * v0 - w0) * g0, (s * v1 - w1) * g1, (s * v2 - w2) * g2
        y0, y1, y2 = k0 * u0 + w0, k1 * u1 + w1, k2 * u2 + w2
        u, y = (u0, u1, u2), (y0, y1, y2)
        z = ((y0 - b * u0) / s, (y1 - b * u1) / s, (y2 - b * u2) / s)
        return u, y, z


def waves(tau: np.ndarray, qdot: np.ndarray, b: float) -> tuple[np.ndarray, np.ndarray]:
    """(v, z) of (4) from a power pair (τ, q̇)."""
    return WaveImpedance(b).waves(tau, qdot)


def power_pair(v: np.ndarray, z: np.ndarray, b: float) -> tuple[np.ndarray, np.ndarray]:
    """(τ, q̇) from the two waves: the inverse of :func:`waves`."""
    return WaveImpedance(b).power_pair(v, z)


def dot(a: np.ndarray, b: np.ndarray) -> float:
    """aᵀb of two short vectors, summed left to right in Python floats.

    Not ``a @ b``: numpy hands 1-D float products to BLAS, whose kernel (and
    with it the order of the sum, so the last bit) depends on the CPU; the
    same scenario must give the same bits on every machine (docs/ARCHITECTURE.md "Determinism").
    """
    total = 0.0
    for x, y in zip(a.tolist(), b.tolist(), strict=True):
        total += x * y
    return total


def wave_power(v: np.ndarray, z: np.ndarray) -> np.ndarray:
    """½(|v|² − |z|²) along the last axis: the power into a port, W (per wave sample)."""
    return 0.5 * np.sum(np.square(v) - np.square(z), axis=-1)
