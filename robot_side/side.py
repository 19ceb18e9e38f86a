"""The robot side as one block: wave end (or direct end), gravity
compensation, torque limit, external torque and the plant.

Each tick k: read the downlink sample in use (z2(t − T2), or yc(t − T2) for
``direct``), compute τs, send the uplink (v1, plus q for position feedback,
or q̇ for direct), then advance the plant one period under the motor torque
τ = sat(−τs + g_c(q)) + τe (eq. (34) with gravity compensation).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from robot_side.gravity import make_compensation
from robot_side.plant import Plant
from robot_side.wave_end import DirectRobotEnd, ExternalTorque, RobotWaveEnd
from wavebed.config import Scenario, joint_vector
from wavebed.messages import uplink_width


class RobotSide:
    """Ports: in ``downlink`` (received vector); out ``uplink`` (sent vector).

    Signals (tick-k values, updated in place): q, qdot, tau_s, tau_motor, z1, v1.
    """

    def __init__(self, scenario: Scenario, model: pin.Model):
        cfg, n = scenario.robot, model.nv
        self.n, self.architecture = n, scenario.architecture
        self.direct = scenario.architecture == "direct"
        self.d2 = scenario.controller.d2 if scenario.architecture == "scattering_gains" else 1.0
        q0 = joint_vector(cfg.q0, n, "robot.q0")
        v0 = joint_vector(cfg.qdot0, n, "robot.qdot0")
        self.plant = Plant(model, scenario.dt, cfg.substeps, cfg.damping, q0, v0)
        self.compensation = make_compensation(cfg, model)
        push = cfg.external_torque
        self.external = ExternalTorque(
            joint_vector(push.torque, n, "robot.external_torque.torque"),
            push.start,
            push.duration,
            scenario.dt,
        )
        self.limit = cfg.torque_limit
        self.wave = RobotWaveEnd(scenario.controller.b, n)
        self.direct_end = DirectRobotEnd(n)
        self.q, self.qdot = q0.copy(), v0.copy()
        self.z1 = np.zeros(n)
        self.tau_motor = np.zeros(n)
        self.tau_s = self.direct_end.tau_s if self.direct else self.wave.tau_s
        self.uplink = np.zeros(uplink_width(scenario.architecture, n))

    def signals(self) -> dict[str, np.ndarray]:
        return {
            "q": self.q,
            "qdot": self.qdot,
            "tau_s": self.tau_s,
            "tau_motor": self.tau_motor,
            "z1": self.z1,
            "v1": self.wave.v1,
        }

    def step(self, tick: int, downlink: np.ndarray) -> np.ndarray:
        """Compute τs and the uplink from the state at tick k, then advance."""
        n, plant = self.n, self.plant
        np.copyto(self.q, plant.q)
        np.copyto(self.qdot, plant.v)
        if self.direct:
            self.direct_end.step(downlink)
            np.copyto(self.uplink, self.qdot)
        else:
            np.multiply(downlink, self.d2, out=self.z1)  # z1 = d2·z2(t − T2), (21)
            self.wave.step(self.z1, self.qdot)
            self.uplink[:n] = self.wave.v1
            if self.uplink.shape[0] > n:
                self.uplink[n:] = self.q  # position feedback sends q, Fig. 5
        np.subtract(self.compensation(self.q), self.tau_s, out=self.tau_motor)
        if self.limit < math.inf:
            np.clip(self.tau_motor, -self.limit, self.limit, out=self.tau_motor)
        if self.external.active:
            plant.step(self.tau_motor + self.external.at(tick))
        else:
            plant.step(self.tau_motor)
        return self.uplink

    def diverged(self, limit: float) -> bool:
        """True once |q|∞ exceeds ``limit`` or the state is not finite."""
        return not (float(np.max(np.abs(self.plant.q))) <= limit)
