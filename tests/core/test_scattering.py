"""The scattering transformation (4) and its power identity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wavebed.core.scattering import power_pair, wave_power, waves

# Wave impedances from tiny to large; the paper uses b = 40 and 50 mN·m·s/rad (Sec. V).
IMPEDANCES = [1e-3, 0.04, 0.05, 1.0, 50.0]

# Float64 rounding: every quantity below is a handful of flops from its
# inputs, so errors are a few ulps of the natural scale of the expression.
# 1e-13 relative leaves ~500 ulps of headroom (measured worst: 6e-16 for the
# power identity, 4e-15 for the inverse, both relative to the scale used).
REL = 1e-13


def _random_pairs(seed: int, rows: int = 2000, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Power pairs (τ, q̇) whose magnitudes span four decades."""
    rng = np.random.default_rng(seed)
    tau = rng.normal(size=(rows, n)) * 10.0 ** rng.uniform(-2, 2, (rows, 1))
    qdot = rng.normal(size=(rows, n)) * 10.0 ** rng.uniform(-2, 2, (rows, 1))
    return tau, qdot


@pytest.mark.parametrize("b", IMPEDANCES)
def test_power_identity_half_wave_energy_difference_equals_tau_dot_qdot(b):
    tau, qdot = _random_pairs(seed=1)
    v, z = waves(tau, qdot, b)
    power = wave_power(v, z)  # ½(|v|² − |z|²), eq. (4) and the proof of Thm 1, (6)
    expected = np.sum(tau * qdot, axis=-1)
    # ½(|v|² + |z|²) = (|τ|² + b²|q̇|²)/(2b): the size of the terms that cancel
    scale = np.sum(tau**2 + (b * qdot) ** 2, axis=-1) / (2 * b)
    assert np.all(np.abs(power - expected) <= REL * scale)


@pytest.mark.parametrize("b", IMPEDANCES)
def test_waves_and_power_pair_are_inverses(b):
    tau, qdot = _random_pairs(seed=2)
    v, z = waves(tau, qdot, b)
    tau_back, qdot_back = power_pair(v, z, b)
    # torque scale |τ| + b|q̇| (what v, z carry, times √(2b)); velocity scale that / b
    torque_scale = np.max(np.abs(tau) + b * np.abs(qdot), axis=-1, keepdims=True)
    assert np.all(np.abs(tau_back - tau) <= REL * torque_scale)
    assert np.all(np.abs(qdot_back - qdot) <= REL * torque_scale / b)

    v_back, z_back = waves(*power_pair(v, z, b), b)
    wave_scale = np.max(np.abs(v) + np.abs(z), axis=-1, keepdims=True)
    assert np.all(np.abs(v_back - v) <= REL * wave_scale)
    assert np.all(np.abs(z_back - z) <= REL * wave_scale)


def test_waves_match_equation_4_for_a_hand_computed_pair():
    # (4) with b = 2: √(2b) = 2, v = (τ + 2q̇)/2, z = (τ − 2q̇)/2
    v, z = waves(np.array([3.0, -1.0]), np.array([0.5, 1.0]), 2.0)
    np.testing.assert_array_equal(v, [2.0, 0.5])
    np.testing.assert_array_equal(z, [1.0, -1.5])


def test_a_matched_load_tau_equals_b_qdot_sends_no_returning_wave():
    # τ = b·q̇ gives z = 0 (no reflection; the reason for K1 = b, [20]) and
    # then all the power rides in v: ½|v|² = τᵀq̇.
    b = 0.04
    qdot = np.array([0.3, -0.2, 1.5])
    v, z = waves(b * qdot, qdot, b)
    np.testing.assert_allclose(z, 0.0, atol=1e-15)
    assert 0.5 * np.sum(v**2) == pytest.approx(b * np.sum(qdot**2), rel=1e-14)
    assert math.isclose(float(wave_power(v, z)), b * float(qdot @ qdot), rel_tol=1e-14)
