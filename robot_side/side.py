"""The robot side as one block: wave end (or direct end), gravity
compensation, torque limit, external torque and the plant.

Each tick k: read the downlink sample in use (z2(t − T2), or yc(t − T2) for
``direct``), compute τs, send the uplink (v1, plus q for position feedback,
or q̇ for direct), then advance the plant one period under the motor torque
τ = sat(−τs + g_c(q)) + τe (eq. (34) with gravity compensation).

Safety: a tick without a new sample uses the loss policy (wavebed/core/loss.py);
once no new sample has come for ``robot.watchdog`` s (after the first one),
the robot is in safe mode — zero incoming wave, so τs = b·q̇, damping only —
until samples flow again. A command that is not finite never reaches the
plant: the tick runs in safe mode instead (counted in ``rejected_commands``;
for ``direct``, a non-finite yc likewise gives τs = b·q̇ for that tick).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from robot_side.gravity import make_compensation
from robot_side.plant import Plant
from robot_side.robots import torque_limits
from robot_side.wave_end import ExternalTorque, RobotWaveEnd
from wavebed.core.loss import LossPolicy
from wavebed.core.messages import downlink_width, uplink_width, wave_width
from wavebed.core.ports import Output, Ports, Sample, signal_widths
from wavebed.core.resolved import ResolvedScenario


class RobotSignals(NamedTuple):
    """The robot side's signals at tick k: the state (q rad, qdot rad/s) at t_k,
    τs and the motor torque (N·m), the waves z1 (in) and v1 (out), the kinetic
    energy ½q̇ᵀM(q)q̇ (J) of that state, and the flags fresh and safe_mode (0/1)."""

    q: np.ndarray
    qdot: np.ndarray
    tau_s: np.ndarray
    tau_motor: np.ndarray
    z1: np.ndarray
    v1: np.ndarray
    kinetic_energy: float
    fresh: float
    safe_mode: float


SCALARS = ("kinetic_energy", "fresh", "safe_mode")


def _finite(x: np.ndarray) -> bool:
    """Every element finite (``np.isfinite(x).all()`` at a fifth of the cost for a few joints)."""
    return all(map(math.isfinite, x.tolist()))


class RobotSide:
    """The robot side block (a SideBlock, wavebed/core/ports.py).

        received: downlink (n) ──► [ RobotSide ] ──► sent: uplink (n, or 2n)
                                         └──► signals: RobotSignals

    received: z2(t − T2), or yc(t − T2) for direct. sent: v1, then q for
    position feedback (Fig. 5), or q̇ for direct. Each tick, from the state
    (q, q̇) at t_k: z1 = d2·z2(t − T2) (21), τs = √(2b)·z1 + b·q̇ and
    v1 = z1 + √(2b)·q̇ (4) (direct: τs = yc(t − T2)), then the plant (34)
    advances one period under τ = sat(g_c(q) − τs) + τe (``tau_motor`` + τe).
    """

    def __init__(self, resolved: ResolvedScenario, model: pin.Model):
        scenario, cfg, n = resolved.scenario, resolved.scenario.robot, resolved.n
        if model.nv != n:
            raise ValueError(f"the robot model has {model.nv} joints, the scenario {n}")
        arch = scenario.architecture
        self.n, self.architecture = n, arch
        self.direct = arch == "direct"
        self.feedback = arch == "position_feedback"
        self.d2 = scenario.controller.d2 if arch == "scattering_gains" else 1.0
        q0, v0 = resolved.q0, resolved.qdot0
        self.plant = Plant(model, scenario.dt, cfg.substeps, cfg.damping, q0, v0, cfg.integrator)
        self.compensation = make_compensation(cfg, model)
        push = cfg.external_torque
        self.external = ExternalTorque(
            resolved.external_torque, push.start, push.duration, scenario.dt
        )
        self.limit = torque_limits(cfg, model)  # per joint, N·m (inf: none)
        self.limited = bool(np.isfinite(self.limit).any())
        self.wave = RobotWaveEnd(scenario.controller.b)
        self.loss = LossPolicy(cfg.loss_policy)
        self.watchdog_ticks = max(1, round(cfg.watchdog / scenario.dt))
        self.stale_ticks = 0
        self.armed = False  # the watchdog starts with the first sample
        self.rejected_commands = 0
        # the Python-float path (_finish3), docs/decisions/0002-compiled-tick.md
        self.floats3 = n == 3
        self.limit3 = self.limit.tolist()
        waves = wave_width(arch, n)
        self.ports = Ports(
            received=downlink_width(arch, n),
            sent=uplink_width(arch, n),
            signals=signal_widths(RobotSignals._fields, n, SCALARS),
            wave=waves,
            loss_policy=cfg.loss_policy if waves else "hold",
            torque="tau_motor",
        )
        zero = np.zeros(n)
        self.signals = RobotSignals(q0, v0, zero, zero, zero, zero, 0.0, 0.0, 0.0)

    def step(self, tick: int, received: Sample) -> Output:
        """Compute τs and the uplink from the state at tick k, then advance.

        A stale ``received`` (not fresh) takes the loss policy; its
        ``unused_energy`` (½|z2|² superseded unused) feeds the passive hold.
        """
        downlink, fresh = received.value, received.fresh
        self.loss.feed(self.d2 * self.d2 * received.unused_energy)  # z1 = d2·z2, (21)
        plant = self.plant
        q, qdot = plant.q, plant.v  # the plant rebinds these on step
        safe = self._watch(fresh)
        if self.direct:
            z1 = v1 = np.zeros(self.n)
            tau_s, uplink = downlink, qdot  # τs(t) = yc(t − T2), Sec. III
            if not _finite(tau_s):  # never a non-finite command: damping only
                self.rejected_commands += 1
                safe, tau_s = True, self.wave.step(z1, qdot)[0]
        else:
            z1 = downlink * self.d2 if self.d2 != 1.0 else downlink  # (21)
            if safe:
                z1 = np.zeros(self.n)
            elif not fresh and self.armed:
                z1 = self.loss.wave(z1, lambda w: self.wave.step(w, qdot)[1])
            if self.floats3:
                return self._finish3(tick, q, qdot, z1, safe, fresh)
            tau_s, v1 = self.wave.step(z1, qdot)
            if not _finite(tau_s):
                self.rejected_commands += 1
                safe, z1 = True, np.zeros(self.n)
                tau_s, v1 = self.wave.step(z1, qdot)
            uplink = np.concatenate((v1, q)) if self.feedback else v1  # Fig. 5
        tau_motor = self.compensation(q) - tau_s
        if self.limited:
            tau_motor = np.clip(tau_motor, -self.limit, self.limit)
        return self._advance(tick, q, qdot, tau_s, tau_motor, z1, v1, uplink, fresh, safe)

    def _finish3(self, tick, q, qdot, z1, safe, fresh) -> Output:
        """The wave end, τ_motor and the uplink for 3 joints in Python floats:
        the operations of the numpy path on the same operands, same bits
        (min(max(x, −L), L) is np.clip's value for every float x, NaN too)."""
        v = qdot.tolist()
        tau, wave_out = self.wave.step3(z1.tolist(), v)
        if not all(map(math.isfinite, tau)):
            self.rejected_commands += 1
            safe, z1 = True, np.zeros(3)
            tau, wave_out = self.wave.step3((0.0, 0.0, 0.0), v)
        g0, g1, g2 = self.compensation(q).tolist()
        motor = (g0 - tau[0], g1 - tau[1], g2 - tau[2])
        if self.limited:
            motor = tuple(min(max(x, -L), L) for x, L in zip(motor, self.limit3, strict=True))
        v1 = np.array(wave_out)
        uplink = np.array((*wave_out, *q.tolist())) if self.feedback else v1  # Fig. 5
        tau_s, tau_motor = np.array(tau), np.array(motor)
        return self._advance(tick, q, qdot, tau_s, tau_motor, z1, v1, uplink, fresh, safe)

    def _advance(self, tick, q, qdot, tau_s, tau_motor, z1, v1, uplink, fresh, safe) -> Output:
        """Kinetic energy of the state at t_k, the plant one period on, the signals."""
        plant = self.plant
        kinetic = plant.kinetic_energy(q, qdot)
        if self.external.applies(tick):
            plant.step(tau_motor + self.external.push)
        else:
            plant.step(tau_motor)
        self.signals = RobotSignals(
            q, qdot, tau_s, tau_motor, z1, v1, kinetic, float(fresh), float(safe)
        )
        return Output(uplink, self.signals)

    def _watch(self, fresh: bool) -> bool:
        """Watchdog: True (safe mode) after watchdog_ticks without a new sample."""
        if fresh:
            self.armed, self.stale_ticks = True, 0
            return False
        self.stale_ticks += 1
        return self.armed and self.stale_ticks > self.watchdog_ticks

    def diverged(self, limit: float) -> bool:
        """True once |q|∞ of the last tick's state exceeds ``limit`` or is not finite."""
        return not (float(np.max(np.abs(self.signals.q))) <= limit)
