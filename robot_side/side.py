"""The robot side as one block: wave end (or direct end), gravity
compensation, torque limit, external torque and the plant.

Each tick k: read the downlink sample in use (z2(t − T2), or yc(t − T2) for
``direct``), compute τs, send the uplink (v1, plus q for position feedback,
or q̇ for direct), then advance the plant one period under the motor torque
τ = sat(−τs + g_c(q)) + τe (eq. (34) with gravity compensation).

Safety: a tick without a new sample uses the loss policy (wavebed/loss.py);
once no new sample has come for ``robot.watchdog`` s (after the first one),
the robot is in safe mode — zero incoming wave, so τs = b·q̇, damping only —
until samples flow again. A command that is not finite never reaches the
plant: the tick runs in safe mode instead (counted in ``rejected_commands``).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from robot_side.gravity import make_compensation
from robot_side.plant import Plant
from robot_side.wave_end import ExternalTorque, RobotWaveEnd
from wavebed.core.loss import Reconstructor
from wavebed.core.scenario import Scenario, joint_vector


class RobotSide:
    """Ports: in ``downlink`` (received vector); out ``uplink`` (sent vector).

    After ``step(k, ...)``, ``signals`` holds the tick-k values named in
    ``SIGNALS``: q, qdot (state at t_k), tau_s, tau_motor, z1, v1.
    """

    SIGNALS = ("q", "qdot", "tau_s", "tau_motor", "z1", "v1")
    FLAGS = ("fresh", "safe_mode")

    def __init__(self, scenario: Scenario, model: pin.Model):
        cfg, n = scenario.robot, model.nv
        self.n, self.architecture = n, scenario.architecture
        self.direct = scenario.architecture == "direct"
        self.feedback = scenario.architecture == "position_feedback"
        self.d2 = scenario.controller.d2 if scenario.architecture == "scattering_gains" else 1.0
        q0 = joint_vector(cfg.q0, n, "robot.q0")
        v0 = joint_vector(cfg.qdot0, n, "robot.qdot0")
        self.plant = Plant(model, scenario.dt, cfg.substeps, cfg.damping, q0, v0, cfg.integrator)
        self.compensation = make_compensation(cfg, model)
        push = cfg.external_torque
        self.external = ExternalTorque(
            joint_vector(push.torque, n, "robot.external_torque.torque"),
            push.start,
            push.duration,
            scenario.dt,
        )
        self.limit = cfg.torque_limit
        self.wave = RobotWaveEnd(scenario.controller.b)
        self.loss = Reconstructor(cfg.loss_policy)
        self.watchdog_ticks = max(1, round(cfg.watchdog / scenario.dt))
        self.stale_ticks = 0
        self.armed = False  # the watchdog starts with the first sample
        self.rejected_commands = 0
        zero = np.zeros(n)
        self.signals: tuple = (q0, v0, zero, zero, zero, zero, 0.0, 0.0)

    def widths(self) -> dict[str, int]:
        return {**dict.fromkeys(self.SIGNALS, self.n), **dict.fromkeys(self.FLAGS, 0)}

    def step(
        self, tick: int, downlink: np.ndarray, fresh: bool = True, unused_energy: float = 0.0
    ) -> np.ndarray:
        """Compute τs and the uplink from the state at tick k, then advance.

        ``fresh``: the downlink sample is new this tick (else: loss policy);
        ``unused_energy``: ½|z2|² of samples delivered this tick but superseded.
        """
        self.loss.feed(self.d2 * self.d2 * unused_energy)  # z1 = d2·z2, (21)
        plant = self.plant
        q, qdot = plant.q, plant.v  # the plant rebinds these on step
        safe = self._watch(fresh)
        if self.direct:
            z1 = v1 = np.zeros(self.n)
            tau_s, uplink = downlink, qdot  # τs(t) = yc(t − T2), Sec. III
        else:
            z1 = downlink * self.d2 if self.d2 != 1.0 else downlink  # (21)
            if safe:
                z1 = np.zeros(self.n)
            elif not fresh and self.armed:
                z1 = self.loss.wave(z1, lambda w: self.wave.step(w, qdot)[1])
            tau_s, v1 = self.wave.step(z1, qdot)
            if not np.isfinite(tau_s).all():
                self.rejected_commands += 1
                safe, z1 = True, np.zeros(self.n)
                tau_s, v1 = self.wave.step(z1, qdot)
            uplink = np.concatenate((v1, q)) if self.feedback else v1  # Fig. 5
        tau_motor = self.compensation(q) - tau_s
        if self.limit < math.inf:
            tau_motor = np.clip(tau_motor, -self.limit, self.limit)
        if self.external.applies(tick):
            plant.step(tau_motor + self.external.push)
        else:
            plant.step(tau_motor)
        self.signals = (q, qdot, tau_s, tau_motor, z1, v1, float(fresh), float(safe))
        return uplink

    def _watch(self, fresh: bool) -> bool:
        """Watchdog: True (safe mode) after watchdog_ticks without a new sample."""
        if fresh:
            self.armed, self.stale_ticks = True, 0
            return False
        self.stale_ticks += 1
        return self.armed and self.stale_ticks > self.watchdog_ticks

    def diverged(self, limit: float) -> bool:
        """True once |q|∞ of the last tick's state exceeds ``limit`` or is not finite."""
        return not (float(np.max(np.abs(self.signals[0]))) <= limit)
