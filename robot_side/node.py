"""The robot node: ``RobotSide`` behind the transport (``wavebed robot``)."""

from __future__ import annotations

import numpy as np

from robot_side.robots import load_model
from robot_side.side import RobotSide
from wavebed.core.messages import downlink_width
from wavebed.core.scenario import Scenario, joint_vector


def build(scenario: Scenario, n: int):
    """(block, width of what it receives, status text function)."""
    model = load_model(scenario.robot.urdf)
    assert model.nv == n, f"the robot model has {model.nv} joints, not {n}"
    block = RobotSide(scenario, model)
    qd = joint_vector(scenario.controller.qd, model.nv, "controller.qd")

    def status() -> str:
        return f"|q - qd| = {np.linalg.norm(block.signals[0] - qd):.4f} rad"

    return block, downlink_width(scenario.architecture, model.nv), status
