"""The scattering transformation (4), the one place it is written down.

For a power pair (τ, q̇) and wave impedance b > 0:
    v = (τ + b·q̇)/√(2b),   z = (τ − b·q̇)/√(2b),
so that ½(|v|² − |z|²) = τᵀq̇ (the power identity), and, given the incoming
wave z and the velocity, τ = √(2b)·z + b·q̇.
"""

from __future__ import annotations

import math

import numpy as np


def waves(tau: np.ndarray, qdot: np.ndarray, b: float) -> tuple[np.ndarray, np.ndarray]:
    """(v, z) of (4) from a power pair (τ, q̇)."""
    s = math.sqrt(2.0 * b)
    return (tau + b * qdot) / s, (tau - b * qdot) / s


def power_pair(v: np.ndarray, z: np.ndarray, b: float) -> tuple[np.ndarray, np.ndarray]:
    """(τ, q̇) from the two waves: the inverse of :func:`waves`."""
    s = math.sqrt(2.0 * b)
    return (v + z) * (s / 2.0), (v - z) / s


def wave_power(v: np.ndarray, z: np.ndarray) -> np.ndarray:
    """½(|v|² − |z|²) along the last axis: the power into a port, W."""
    return 0.5 * (np.sum(np.square(v), axis=-1) - np.sum(np.square(z), axis=-1))
