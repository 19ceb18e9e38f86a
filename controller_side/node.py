"""The controller node: ``ControllerSide`` behind the transport (``wavebed controller``)."""

from __future__ import annotations

import numpy as np

from controller_side.side import ControllerSide
from wavebed.core.messages import uplink_width
from wavebed.core.scenario import Scenario


def build(scenario: Scenario, n: int):
    """(block, width of what it receives, status text function) for ``n`` joints."""
    block = ControllerSide(scenario, n)

    def status() -> str:
        return f"|yc| = {np.linalg.norm(block.signals[2]):.4f} N·m"

    return block, uplink_width(scenario.architecture, n), status
