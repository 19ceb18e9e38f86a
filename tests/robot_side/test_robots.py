"""Robots by name (shipped Omni, example-robot-data) or by URDF path."""

from __future__ import annotations

import re
import shutil

import pytest

from robot_side.robots import load_model, urdf_path
from wavebed.core.schema import ScenarioError


@pytest.mark.parametrize(("name", "nv"), [("omni", 3), ("ur5", 6), ("panda", 9)])
def test_robot_names_resolve_to_models_with_plain_joint_vectors(name, nv):
    model = load_model(name)
    assert (model.nq, model.nv) == (nv, nv)


def test_a_urdf_path_loads_the_same_model_as_its_name(tmp_path, omni_urdf):
    copy = tmp_path / "omni_copy.urdf"
    shutil.copy(omni_urdf, copy)
    by_path, by_name = load_model(str(copy)), load_model("omni")
    assert urdf_path(str(copy)) == copy
    assert (
        by_path.names.tolist()
        == by_name.names.tolist()
        == [
            "universe",
            "yaw",
            "shoulder",
            "elbow",
        ]
    )


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("nosuchbot", "robot.urdf: unknown robot 'nosuchbot'"),
        ("missing/robot.urdf", "robot.urdf: no such file 'missing/robot.urdf'"),
    ],
)
def test_unknown_robots_are_scenario_errors(spec, message):
    with pytest.raises(ScenarioError, match=re.escape(message)):
        load_model(spec)


def test_unreadable_urdf_is_a_scenario_error(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j'")
    with pytest.raises(ScenarioError, match=r"robot\.urdf: cannot read"):
        load_model(str(bad))
