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

The arithmetic is robot_side/tick.py's, compiled; this class holds the config
and the state (the plant's q, q̇, the loss policy's budget, the watchdog's
counters) and calls it once a tick (twice with a plant of your own: the
command, then :meth:`Plant.step`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from robot_side import tick as compiled
from robot_side.gravity import make_compensation
from robot_side.plant import Plant
from robot_side.rigid_body import RigidBody
from robot_side.robots import torque_limits
from robot_side.wave_end import ExternalTorque, RobotWaveEnd
from wavebed.core.compiled import announce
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
        self.n, self.architecture, self.model = n, arch, model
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
        self.limit = np.ascontiguousarray(torque_limits(cfg, model), dtype=float)  # N·m
        self.limited = bool(np.isfinite(self.limit).any())
        self.wave = RobotWaveEnd(scenario.controller.b)
        self.loss = LossPolicy(cfg.loss_policy)
        self.watchdog_ticks = max(1, round(cfg.watchdog / scenario.dt))
        self.counters = np.zeros(3, dtype=np.int64)  # stale ticks, armed, rejected commands
        self.body = RigidBody(model)  # g(q), the kinetic energy and the shipped plant
        self.packed = self.body.packed()
        self._config: tuple[np.ndarray, np.ndarray] | None = None  # built on the first step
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
        self._load()

    def _load(self) -> None:
        """Compile or load the compiled tick now, not on the first tick: one tick on
        copies of the state (the block's own state is left as it is)."""
        announce(compiled.step)
        ints, floats = self.config()
        compiled.step(
            ints, floats, self.limit, self.external.push, *self.packed, self.loss.state.copy(),
            self.counters.copy(), self.plant.q, self.plant.v, np.zeros(self.ports.received),
            False, 0.0, 0,
        )  # fmt: skip

    def config(self) -> tuple[np.ndarray, np.ndarray]:
        """The compiled tick's ``ints`` and ``floats`` (robot_side/tick.py) from the block
        as it is now (its plant, compensation, push and gains)."""
        plant, push, wave = self.plant, self.external, self.wave.impedance
        ints = dict(
            architecture=compiled.ARCHITECTURES.index(self.architecture),
            loss=self.loss.code,
            gravity=self.compensation.code,
            limited=int(self.limited),
            push_active=int(push.active),
            push_first=push.first,
            push_last=push.last,
            watchdog_ticks=self.watchdog_ticks,
            substeps=plant.substeps,
            integrator=plant.code,
        )
        floats = dict(
            d2=self.d2,
            b=wave.b,
            root=wave.root,
            h=plant.h,
            damping=plant.damping,
            forearm=self.compensation.forearm,
            upper_arm=self.compensation.upper_arm,
        )
        return (
            np.array([ints[k] for k in compiled.INTS], dtype=np.int64),
            np.array([floats[k] for k in compiled.FLOATS], dtype=float),
        )

    @property
    def stale_ticks(self) -> int:
        return int(self.counters[compiled.STALE_TICKS])

    @property
    def armed(self) -> bool:
        """The watchdog starts with the first sample."""
        return bool(self.counters[compiled.ARMED])

    @property
    def rejected_commands(self) -> int:
        """Ticks whose command was not finite (run in safe mode instead)."""
        return int(self.counters[compiled.REJECTED])

    def step(self, tick: int, received: Sample) -> Output:
        """Compute τs and the uplink from the state at tick k, then advance
        (robot_side.tick.command, then the plant).

        A stale ``received`` (not fresh) takes the loss policy; its
        ``unused_energy`` (½|z2|² superseded unused) feeds the passive hold.
        """
        plant, packed = self.plant, self.packed
        q, qdot = plant.q, plant.v  # the plant rebinds these on step
        ints, floats = self._config or self._configure()
        value, fresh, unused = received.value, bool(received.fresh), float(received.unused_energy)
        args = (ints, floats, self.limit, self.external.push, *packed, self.loss.state)
        state = (self.counters, q, qdot, value, fresh, unused, tick)
        if plant.compiled and plant.model is self.model:
            flat, kinetic, safe = compiled.step(*args, *state)
            n, sent = self.n, self.ports.sent
            uplink, tau_s, tau_motor = (
                flat[:sent],
                flat[sent : sent + n],
                flat[sent + n : sent + 2 * n],
            )
            z1, v1 = flat[sent + 2 * n : sent + 3 * n], flat[sent + 3 * n : sent + 4 * n]
            plant.q, plant.v = flat[sent + 4 * n : sent + 5 * n], flat[sent + 5 * n :]
        else:
            out = compiled.command(*args, *state)
            uplink, tau_s, tau_motor, z1, v1, kinetic, safe, applied = out
            plant.step(applied)
        self.signals = RobotSignals(
            q, qdot, tau_s, tau_motor, z1, v1, kinetic, float(fresh), float(safe)
        )
        return Output(uplink, self.signals)

    def _configure(self) -> tuple[np.ndarray, np.ndarray]:
        """The config, built on the first step (after a subclass set its plant)."""
        self._config = self.config()
        return self._config

    def diverged(self, limit: float) -> bool:
        """True once |q|∞ of the last tick's state exceeds ``limit`` or is not finite."""
        return not (float(np.max(np.abs(self.signals.q))) <= limit)
