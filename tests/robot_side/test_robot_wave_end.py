"""The robot's end of the scattering transformation (4)."""

from __future__ import annotations

import numpy as np
import pytest

from robot_side.wave_end import ExternalTorque, RobotWaveEnd
from wavebed.core.scattering import power_pair, waves

# A few flops from the inputs: a few ulps of |τs| + b|q̇| (measured ≤ 4e-16
# relative); 1e-13 leaves ample headroom.
REL = 1e-13


@pytest.mark.parametrize("b", [0.01, 0.04, 0.05, 2.0])
def test_robot_wave_end_outputs_satisfy_equation_4_with_z1_as_incoming_wave(b):
    rng = np.random.default_rng(7)
    end = RobotWaveEnd(b)
    for _ in range(200):
        z1, qdot = rng.normal(size=3), rng.normal(size=3) * 10.0 ** rng.uniform(-2, 1)
        tau_s, v1 = end.step(z1, qdot)
        # (4): v1 = (τs + b q̇)/√(2b) and z1 = (τs − b q̇)/√(2b)
        v_ref, z_ref = waves(tau_s, qdot, b)
        scale = np.max(np.abs(tau_s) + b * np.abs(qdot))
        assert np.max(np.abs(v1 - v_ref)) <= REL * scale
        assert np.max(np.abs(z1 - z_ref)) <= REL * scale
        # equivalently, (τs, q̇) is the power pair of the waves (v1, z1)
        tau_back, qdot_back = power_pair(v1, z1, b)
        assert np.max(np.abs(tau_back - tau_s)) <= REL * scale
        assert np.max(np.abs(qdot_back - qdot)) <= REL * scale / b


def test_robot_wave_end_power_in_equals_power_out():
    # ½(|v1|² − |z1|²) = τsᵀq̇: the robot end stores and dissipates nothing (Thm 1 proof, (6)).
    b = 0.04
    end = RobotWaveEnd(b)
    z1, qdot = np.array([0.2, -0.1, 0.05]), np.array([1.0, 0.3, -2.0])
    tau_s, v1 = end.step(z1, qdot)
    wave_power = 0.5 * (v1 @ v1 - z1 @ z1)
    assert wave_power == pytest.approx(tau_s @ qdot, rel=1e-13)


def test_robot_wave_end_with_nothing_received_applies_pure_damping_b():
    # Before the first z2 arrives, z1 = 0 (signals are zero for t < 0): τs = b q̇.
    end = RobotWaveEnd(0.05)
    tau_s, v1 = end.step(np.zeros(3), np.array([1.0, -2.0, 0.5]))
    np.testing.assert_allclose(tau_s, [0.05, -0.1, 0.025], rtol=1e-15)
    np.testing.assert_allclose(v1, np.sqrt(2 * 0.05) * np.array([1.0, -2.0, 0.5]), rtol=1e-15)


def test_external_torque_is_a_rectangular_push_on_its_ticks():
    push = ExternalTorque(np.array([0.0, 0.1, 0.0]), start=0.5, duration=0.25, dt=0.001)
    assert [push.applies(k) for k in (499, 500, 749, 750)] == [False, True, True, False]
    assert not ExternalTorque(np.zeros(3), 0.5, 0.25, 0.001).applies(600)  # zero torque: off
