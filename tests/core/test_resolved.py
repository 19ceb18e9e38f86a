"""Resolving a scenario for its robot: every per-joint value an n-vector, once."""

from __future__ import annotations

import numpy as np
import pytest

from controller_side.node import build
from wavebed.core.resolved import resolve
from wavebed.core.scenario_load import scenario_from_dict
from wavebed.core.schema import ScenarioError


def _scenario(robot=None, **controller):
    return scenario_from_dict({"robot": robot or {}, "controller": {"qd": [0.4], **controller}})


def test_scalars_and_single_values_become_one_value_per_joint():
    r = resolve(_scenario({"q0": [0.1, 0.2, 0.3]}, K1=0.05, K2=[0.1, 0.2, 0.3]), 3)
    np.testing.assert_array_equal(r.K1, [0.05] * 3)
    np.testing.assert_array_equal(r.K2, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(r.qd, [0.4] * 3)
    np.testing.assert_array_equal(r.xc0, [0.1, 0.2, 0.3])  # empty xc0 means q(0)
    np.testing.assert_array_equal(r.qdot0, 0.0)
    np.testing.assert_array_equal(r.external_torque, 0.0)
    assert (r.n, r.joint_names) == (3, ("joint1", "joint2", "joint3"))


def test_resolved_vectors_are_read_only():
    r = resolve(_scenario(), 3)
    with pytest.raises(ValueError, match="read-only"):
        r.K1[0] = 1.0


def test_a_vector_of_the_wrong_length_names_its_key():
    with pytest.raises(ScenarioError, match=r"controller.K2: expected 7 values .* got 3"):
        resolve(_scenario(K2=[0.1, 0.2, 0.3]), 7)


def test_the_controller_node_needs_only_the_resolved_scenario():
    # no URDF is read: the joint count and gains come with the resolved scenario
    r = resolve(_scenario({"urdf": "/nonexistent/robot.urdf"}), 4)
    block, status = build(r)
    assert block.ports.received == 4 and block.ports.sent == 4
    assert status().startswith("|yc| = 0.0000")
