"""The controller node: ``ControllerSide`` behind the transport (``wavebed controller``).

It needs no robot model: the joint count and the per-joint gains come from
the resolved scenario its caller passes.
"""

from __future__ import annotations

import numpy as np

from controller_side.side import ControllerSide
from wavebed.core.resolved import ResolvedScenario


def build(resolved: ResolvedScenario):
    """(block, status text function) for the resolved scenario."""
    block = ControllerSide(resolved)

    def status() -> str:
        return f"|yc| = {np.linalg.norm(block.signals.yc):.4f} N·m"

    return block, status
