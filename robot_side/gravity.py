"""Gravity compensation: the term added to the motor torque so that the
plant behaves as the gravity-free (2)/(34) the paper analyses.

- ``exact``: g(q) from the model (Pinocchio's generalized gravity);
- ``paper36``: the paper's identified formula (36) for the 3-DOF Omni,
  g = [0, A·sin(q2+q3) + B·cos(q2), A·sin(q2+q3)], A = ½m3·g·l2,
  B = ½(m2+m3)·g·l1; change A, B to study model mismatch;
- ``none``: no compensation (gravity acts on the closed loop).
Port: q (rad) → compensation torque (N·m), written into ``self.torque``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from wavebed.core.scenario import RobotConfig
from wavebed.core.schema import ScenarioError


class ExactGravity:
    """g(q) from the model."""

    def __init__(self, model: pin.Model):
        self.model, self.data = model, model.createData()
        self.torque = np.zeros(model.nv)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        self.torque = pin.computeGeneralizedGravity(self.model, self.data, q)
        return self.torque


class Paper36Gravity:
    """Eq. (36): forearm amplitude A and upper-arm amplitude B, N·m."""

    def __init__(self, forearm: float, upper_arm: float):
        self.forearm, self.upper_arm = forearm, upper_arm
        self.torque = np.zeros(3)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        s23 = self.forearm * math.sin(q[1] + q[2])
        self.torque[1] = s23 + self.upper_arm * math.cos(q[1])
        self.torque[2] = s23
        return self.torque


class NoCompensation:
    """Zero compensation."""

    def __init__(self, nv: int):
        self.torque = np.zeros(nv)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        return self.torque


def make_compensation(config: RobotConfig, model: pin.Model):
    """The compensation block the robot config asks for."""
    if config.gravity_compensation == "exact":
        return ExactGravity(model)
    if config.gravity_compensation == "none":
        return NoCompensation(model.nv)
    if model.nv != 3:
        raise ScenarioError(
            "robot.gravity_compensation: 'paper36' is the 3-joint Omni formula (36); "
            f"this robot has {model.nv} joints"
        )
    return Paper36Gravity(config.paper36.forearm, config.paper36.upper_arm)
