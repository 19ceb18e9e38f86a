"""Gravity compensation: the term added to the motor torque so that the
plant behaves as the gravity-free (2)/(34) the paper analyses.

- ``exact``: g(q) from the model (robot_side.rigid_body: Pinocchio's generalized
  gravity, the same bits);
- ``paper36``: the paper's identified formula (36) for the 3-DOF Omni,
  g = [0, A·sin(q2+q3) + B·cos(q2), A·sin(q2+q3)], A = ½m3·g·l2,
  B = ½(m2+m3)·g·l1; change A, B to study model mismatch;
- ``none``: no compensation (gravity acts on the closed loop).
Port: q (rad) → compensation torque (N·m). The arithmetic is :func:`compensation`
(compiled, called by the robot tick); the classes call it from Python.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from robot_side import rigid_body_algorithms as alg
from robot_side.rigid_body import Arrays, RigidBody, Work, work_for
from wavebed.core.scenario import RobotConfig
from wavebed.core.schema import ScenarioError

if TYPE_CHECKING:
    import pinocchio as pin

NONE, EXACT, PAPER36 = 0, 1, 2  # the compiled code's codes


@njit(cache=True)
def compensation(kind, model, work, forearm, upper_arm, q, out):
    """The compensation torque at q into ``out`` (N·m): ``kind`` NONE (zeros), EXACT
    (g(q) of ``model``, robot_side.rigid_body.Arrays, scratch ``work``) or PAPER36 (36)
    with the forearm and upper-arm amplitudes A, B (N·m)."""
    if kind == EXACT:
        alg.gravity(model, work, q, out)
    elif kind == PAPER36:
        s23 = forearm * math.sin(q[1] + q[2])
        out[0] = 0.0
        out[1] = s23 + upper_arm * math.cos(q[1])
        out[2] = s23
    else:
        out[:] = 0.0


def no_model() -> tuple[Arrays, Work]:
    """The arrays of a model without joints (what a compensation with no model passes)."""
    z = np.zeros
    arrays = Arrays(
        parent=z(1, np.int64), kind=z(1, np.int64), axis=z((1, 3)), rot=z((1, 3, 3)),
        pos=z((1, 3)), mass=z(1), lever=z((1, 3)), inertia=z((1, 3, 3)), gravity=z(6),
        armature=z(0),
    )  # fmt: skip
    return arrays, work_for(arrays)


class Compensation:
    """A compensation block: ``code`` (NONE, EXACT, PAPER36), the amplitudes of (36)
    and the model's arrays; ``__call__(q)`` → a new array of the torque (N·m)."""

    code = NONE
    forearm = upper_arm = 0.0

    def __init__(self, nv: int, model: pin.Model | None = None):
        self.nv = nv
        self.arrays, self.work = no_model() if model is None else RigidBody(model).model()

    def __call__(self, q: np.ndarray) -> np.ndarray:
        out = np.zeros(self.nv)
        compensation(self.code, self.arrays, self.work, self.forearm, self.upper_arm, q, out)
        return out


class ExactGravity(Compensation):
    """g(q) from the model."""

    code = EXACT

    def __init__(self, model: pin.Model):
        super().__init__(model.nv, model)


class Paper36Gravity(Compensation):
    """Eq. (36): forearm amplitude A and upper-arm amplitude B, N·m (3 joints)."""

    code = PAPER36

    def __init__(self, forearm: float, upper_arm: float):
        super().__init__(3)
        self.forearm, self.upper_arm = forearm, upper_arm


class NoCompensation(Compensation):
    """Zero compensation."""


def make_compensation(config: RobotConfig, model: pin.Model) -> Compensation:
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
