"""Continuous joints, locked joints, URDF limits, per-robot defaults, names that help."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

from robot_side.robots import joint_limits, load_model, load_resolved
from wavebed.analysis.results import complete_signals, human_summary, summarize
from wavebed.core.scenario_load import load_scenario, scenario_from_dict
from wavebed.core.schema import ScenarioError
from wavebed.inprocess import simulate

# A 2-link arm: a continuous base joint (ROS style: no position limits) and a
# revolute elbow with position and effort limits.
TWO_LINK = """<robot name="two_link">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0 0 0.2"/><mass value="0.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial>
  </link>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit effort="2.0" velocity="10"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="1.5" effort="0.05" velocity="10"/>
  </joint>
</robot>
"""
PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


@pytest.fixture
def two_link(tmp_path):
    path = tmp_path / "two_link.urdf"
    path.write_text(TWO_LINK)
    return str(path)


def _scenario(urdf: str, **robot) -> dict:
    return {
        "t_end": 1.0,
        "robot": {"urdf": urdf, **robot},
        "controller": {"qd": [0.3, 0.2]},
        "delay": {"T1": {"value": 0.01}, "T2": {"value": 0.01}},
    }


def test_a_continuous_joint_is_an_angle_with_the_dynamics_of_pinocchios_own_model(two_link):
    model = load_model(two_link)
    assert (model.nq, model.nv) == (2, 2) and list(model.names[1:]) == ["spin", "elbow"]
    native = pin.buildModelFromUrdf(two_link)  # continuous as RUBX: nq = 3, nv = 2
    assert (native.nq, native.nv) == (3, 2)
    angle, elbow, v, tau = 4.0, 0.7, np.array([0.5, -0.3]), np.array([0.02, -0.01])
    ours = pin.aba(model, model.createData(), np.array([angle, elbow]), v, tau)
    theirs = pin.aba(
        native, native.createData(), np.array([np.cos(angle), np.sin(angle), elbow]), v, tau
    )
    np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12)


def test_a_continuous_joint_has_no_position_limits_and_keeps_its_effort_limit(two_link):
    limits = joint_limits(load_model(two_link))
    assert limits.lower.tolist() == [-np.inf, -1.0] and limits.upper.tolist() == [np.inf, 1.5]
    assert limits.effort.tolist() == [2.0, 0.05]


def test_a_robot_with_a_continuous_joint_runs_from_beyond_one_turn(two_link):
    scenario = scenario_from_dict(_scenario(two_link, q0=[7.0, 0.0]))  # 7 rad > 2π: allowed
    raw = simulate(scenario)
    assert np.all(np.isfinite(raw.signals["q"])) and raw.signals["q"][0, 0] == 7.0


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("q0", [0.0, 1.6], "robot.q0: elbow = 1.6 is outside its URDF position limits [-1, 1.5]"),
        ("qd", [0.0, -1.2], "controller.qd: elbow = -1.2 is outside its URDF position limits"),
    ],
)
def test_q0_and_qd_outside_the_urdf_position_limits_are_refused_in_one_line(
    two_link, key, value, message
):
    data = _scenario(two_link)
    (data["robot"] if key == "q0" else data["controller"])[key] = value
    with pytest.raises(ScenarioError, match=re.escape(message)):
        load_resolved(scenario_from_dict(data))


def test_an_exceeded_effort_limit_is_a_warning_and_a_summary_field(two_link):
    # qd far from q0 with a stiff K2: the elbow needs more than its 0.05 N·m (URDF)
    data = _scenario(two_link)
    data["controller"].update(qd=[0.0, 1.0], K2=2.0)
    raw = simulate(scenario_from_dict(data))
    summary = summarize(raw, complete_signals(raw))
    effort = summary["effort"]
    assert effort["effort_limits"] == [2.0, 0.05] and effort["exceeded"] == ["elbow"]
    assert effort["peak_abs_torque"][1] > 0.05
    assert np.max(np.abs(raw.signals["tau_motor"][:, 1])) == effort["peak_abs_torque"][1]
    assert "  warning: elbow: peak |motor torque|" in human_summary(summary)


def test_locked_joints_leave_the_others_with_their_names():
    model = load_model("panda", tuple(PANDA_FINGERS))
    assert model.nv == 7 and list(model.names[1:]) == [f"panda_joint{i}" for i in range(1, 8)]


def test_locking_an_unknown_joint_lists_the_joints():
    with pytest.raises(ScenarioError, match=r"robot.lock_joints: panda.urdf has no joint 'grip'"):
        load_model("panda", ("grip",))


def test_another_robot_by_name_gets_its_defaults_instead_of_the_files_omni_lists(scenarios_dir):
    _, resolved = load_resolved(
        load_scenario(scenarios_dir / "paper_fig6.toml", ["robot.urdf=ur5"])
    )
    assert resolved.joint_names[0] == "shoulder_pan_joint" and resolved.n == 6
    # robot_side/robot_defaults.py: the upright pose, the set point 0.2 rad away
    np.testing.assert_allclose(resolved.q0, [0.0, -1.5708, 0.0, -1.5708, 0.0, 0.0])
    np.testing.assert_allclose(resolved.qd - resolved.q0, 0.2)
    assert resolved.K1.tolist() == [0.04] * 6  # the file's scalar stays: it broadcasts


def test_a_scalar_q0_is_broadcast_like_a_scalar_gain(scenarios_dir):
    _, resolved = load_resolved(load_scenario(scenarios_dir / "paper_fig6.toml", ["robot.q0=0.1"]))
    assert resolved.q0.tolist() == [0.1, 0.1, 0.1]


def test_an_unknown_robot_name_lists_the_names_that_work():
    with pytest.raises(ScenarioError) as err:
        load_model("kinova")
    text = str(err.value)
    assert text.startswith("robot.urdf: unknown robot 'kinova' (a path to a .urdf file, or one of:")
    assert all(f" {name}," in text for name in ("omni", "panda", "ur5", "ur5_robot"))


def test_wrong_lengths_are_named_together_in_one_line(scenarios_dir):
    overrides = ["robot.urdf=ur5", "robot.q0=[0, 0]", "controller.qd=[0, 0, 0]"]
    with pytest.raises(ScenarioError) as err:
        load_resolved(load_scenario(scenarios_dir / "paper_fig6.toml", overrides))
    assert str(err.value).startswith(
        "robot.q0, controller.qd: expected 6 values each (one per joint of ur5), got 2, 3;"
    )


@pytest.mark.slow
def test_panda_with_locked_fingers_converges_as_the_readme_says(scenarios_dir):
    # README "A short tour": K1 = b = 1 N·m·s/rad for the Panda's inertia; settles at ~16 s
    overrides = [
        "robot.urdf=panda",
        'robot.lock_joints=["panda_finger_joint1", "panda_finger_joint2"]',
        "controller.K1=1",
        "controller.b=1",
        "t_end=20",
    ]
    raw = simulate(load_scenario(scenarios_dir / "paper_fig6.toml", overrides))
    summary = summarize(raw, complete_signals(raw))
    assert summary["status"] == "converged", summary["final_error"]
    assert summary["joint_names"] == [f"panda_joint{i}" for i in range(1, 8)]


def test_a_floating_joint_is_refused_at_load_naming_it(tmp_path):
    path = tmp_path / "floating.urdf"
    floating = 'name="spin" type="floating"'
    path.write_text(TWO_LINK.replace('name="spin" type="continuous"', floating))
    with pytest.raises(ScenarioError, match=r"joint 'spin' is a JointModelFreeFlyer; only "):
        load_model(str(path))
