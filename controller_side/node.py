"""The controller node: ``ControllerSide`` behind the transport (``wavebed controller``)."""

from __future__ import annotations

import numpy as np

from controller_side.side import ControllerSide
from robot_side.robots import load_model
from wavebed.config import Scenario
from wavebed.messages import uplink_width


def build(scenario: Scenario):
    """(block, width of what it receives, status text function)."""
    n = load_model(scenario.robot.urdf).nv  # the controller needs the joint count only
    block = ControllerSide(scenario, n)

    def status() -> str:
        return f"|yc| = {np.linalg.norm(block.signals[2]):.4f} N·m"

    return block, uplink_width(scenario.architecture, n), status
