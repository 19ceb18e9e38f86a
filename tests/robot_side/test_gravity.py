"""Gravity compensation: the Omni URDF reproduces the paper's identified formula (36)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_side.gravity import ExactGravity, NoCompensation, Paper36Gravity, make_compensation
from robot_side.robots import load_model
from wavebed.core.scenario import Paper36Config, RobotConfig
from wavebed.core.schema import ScenarioError


def test_omni_model_gravity_equals_paper_formula_36_for_random_q():
    # (36): g = [0, A sin(q2+q3) + B cos q2, A sin(q2+q3)] with A = ½m3·g·l2 = 70 mN·m
    # and B = ½(m2+m3)·g·l1 = 85 mN·m (Sec. V). Measured worst difference 8e-17 N·m.
    exact = ExactGravity(load_model("omni"))
    formula = Paper36Gravity(forearm=0.070, upper_arm=0.085)
    rng = np.random.default_rng(36)
    for q in rng.uniform(-math.pi, math.pi, size=(2000, 3)):
        np.testing.assert_allclose(exact(q), formula(q), rtol=0, atol=1e-12)


def test_paper36_formula_by_hand_at_three_poses():
    g = Paper36Gravity(0.070, 0.085)
    np.testing.assert_allclose(g(np.zeros(3)), [0, 0.085, 0], atol=1e-16)  # arm level, forearm down
    np.testing.assert_allclose(g(np.array([1.0, math.pi / 2, 0])), [0, 0.070, 0.070], atol=1e-16)
    np.testing.assert_allclose(g(np.array([0, 0, math.pi / 2])), [0, 0.155, 0.070], atol=1e-16)


def test_paper36_defaults_are_the_papers_identified_amplitudes():
    assert Paper36Config() == Paper36Config(forearm=0.070, upper_arm=0.085)  # Sec. V, mN·m → N·m


def test_make_compensation_picks_the_configured_block():
    model = load_model("omni")
    assert isinstance(make_compensation(RobotConfig(), model), ExactGravity)
    none = make_compensation(RobotConfig(gravity_compensation="none"), model)
    assert isinstance(none, NoCompensation)
    np.testing.assert_array_equal(none(np.ones(3)), 0.0)
    paper = make_compensation(
        RobotConfig(gravity_compensation="paper36", paper36=Paper36Config(0.05, 0.1)), model
    )
    assert isinstance(paper, Paper36Gravity)
    assert (paper.forearm, paper.upper_arm) == (0.05, 0.1)


def test_paper36_on_a_robot_that_is_not_the_omni_is_a_scenario_error():
    with pytest.raises(ScenarioError, match=r"robot\.gravity_compensation: 'paper36'"):
        make_compensation(RobotConfig(gravity_compensation="paper36"), load_model("ur5"))
