"""Scenario configuration: frozen dataclasses loaded once from TOML.

A scenario file is plain TOML whose tables mirror the dataclasses below
(`[robot]`, `[controller]`, `[delay.T1]`, ...). Every value is checked on
load; a bad one raises :class:`ScenarioError` with a one-line message that
names the key, e.g. ``robot.damping: expected a number, got 'lots'``.

Units are SI throughout (rad, rad/s, N·m, s). The paper's experiment gains
are in mN·m: its K1 = 40 is 0.040 N·m·s/rad here.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wavebed.core.schema import ScenarioError, build, parse_override, set_path

ARCHITECTURES = ("direct", "scattering", "scattering_gains", "position_feedback")
DELAY_KINDS = ("constant", "sinusoid", "trace", "random", "paper37", "paper38")
LOSS_POLICIES = ("zero", "hold", "passive_hold")
COMPENSATIONS = ("exact", "paper36", "none")
INTEGRATORS = ("rk4", "semi_implicit_euler")  # robot_side/plant.py implements them

Vector = tuple[float, ...]
Gain = float | tuple[float, ...]


@dataclass(frozen=True)
class DelayConfig:
    """One direction's delay T(t), a function of the receive time (DESIGN §3).

    kind: ``constant`` (T = value), ``sinusoid`` (T = offset + amplitude·
    sin(2π·frequency·t + phase)), ``trace`` (piecewise linear from a CSV file
    of ``t,delay`` rows, seconds; ``loop`` repeats it), ``random`` (piecewise
    linear through seeded knots every ``interval`` s in offset ± amplitude,
    |Ṫ| ≤ ``rate`` < 1 so it stays causal), or the paper's presets
    ``paper37`` / ``paper38`` (eqs. (37), (38); the channel picks T1 or T2).
    """

    kind: str = "constant"
    value: float = 0.0
    offset: float = 0.0
    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0
    file: str = ""
    loop: bool = False
    rate: float = 0.5
    interval: float = 0.1


@dataclass(frozen=True)
class DelaysConfig:
    """T1: robot → controller; T2: controller → robot (paper's Fig. 3)."""

    T1: DelayConfig = field(default_factory=DelayConfig)
    T2: DelayConfig = field(default_factory=DelayConfig)


@dataclass(frozen=True)
class GilbertElliottConfig:
    """Burst loss: a two-state Markov chain stepped once per packet (off while
    p_enter_bad = 0); a packet is lost with loss_good / loss_bad in each state."""

    p_enter_bad: float = 0.0
    p_leave_bad: float = 0.5
    loss_good: float = 0.0
    loss_bad: float = 1.0


@dataclass(frozen=True)
class BlackoutConfig:
    """The link is down on [start, end) s: every packet sent then is lost."""

    start: float = 0.0
    end: float = 0.0


@dataclass(frozen=True)
class ImpairmentConfig:
    """What one direction of the link does besides delaying, all seeded by
    (scenario seed, channel, sequence): Bernoulli ``loss``, Gilbert-Elliott
    bursts, ``duplicate`` probability, ``jitter`` (s: each packet waits an
    extra uniform [0, jitter], which reorders), and blackout windows."""

    loss: float = 0.0
    gilbert_elliott: GilbertElliottConfig = field(default_factory=GilbertElliottConfig)
    duplicate: float = 0.0
    jitter: float = 0.0
    blackout: tuple[BlackoutConfig, ...] = ()


@dataclass(frozen=True)
class ImpairmentsConfig:
    """T1: robot → controller; T2: controller → robot."""

    T1: ImpairmentConfig = field(default_factory=ImpairmentConfig)
    T2: ImpairmentConfig = field(default_factory=ImpairmentConfig)


@dataclass(frozen=True)
class ExternalTorqueConfig:
    """A rectangular push τe (N·m per joint) on [start, start + duration) s."""

    start: float = 0.0
    duration: float = 0.0
    torque: Vector = ()


@dataclass(frozen=True)
class Paper36Config:
    """Amplitudes of the paper's gravity formula (36), N·m."""

    forearm: float = 0.070  # ½·m3·g·l2 = 70 mN·m (paper, Sec. V)
    upper_arm: float = 0.085  # ½·(m2 + m3)·g·l1 = 85 mN·m (paper, Sec. V)


@dataclass(frozen=True)
class RobotConfig:
    """The plant (34): M(q)q̈ + C(q,q̇)q̇ + Bn·q̇ = −τs + τe, gravity compensated.

    urdf: ``omni`` (shipped PHANToM Omni), a robot of example-robot-data by
    name (``panda``, ``ur5``, ...), or a path to a URDF file.
    damping: Bn, N·m·s/rad. substeps: physics steps per control period (1 by
    default). integrator: ``rk4`` (default, 4th order) or
    ``semi_implicit_euler`` (faster, first order; see robot_side/plant.py).
    gravity_compensation: ``exact`` (from the model), ``paper36`` (eq. (36),
    Omni only) or ``none``. torque_limit: |motor torque| bound per joint, N·m.
    loss_policy: what a tick without a new downlink sample uses: ``zero``
    (passive: zero wave, pure damping b), ``hold`` (the last sample, as the
    paper's (5)/(21)/(25) read literally; not passive in general) or
    ``passive_hold`` (hold, never with more energy than the recomputed wave).
    watchdog: s without any new sample before the robot enters safe mode
    (zero incoming wave: damping only) until samples flow again.
    """

    urdf: str = "omni"
    q0: Vector = ()
    qdot0: Vector = ()
    damping: float = 0.0
    substeps: int = 1
    integrator: str = "rk4"
    gravity_compensation: str = "exact"
    paper36: Paper36Config = field(default_factory=Paper36Config)
    torque_limit: float = math.inf
    external_torque: ExternalTorqueConfig = field(default_factory=ExternalTorqueConfig)
    loss_policy: str = "zero"
    watchdog: float = 0.05


@dataclass(frozen=True)
class ControllerConfig:
    """Controller (3) or (24) and the wave impedance of (4).

    qd: set point (rad). K1 (N·m·s/rad), K2 (N·m/rad): scalars or one per
    joint. b: wave impedance (N·m·s/rad), K1 = b avoids wave reflection.
    xc0: initial controller state x_c(0); empty means q(0). d1, d2: the
    channel gains of (21), used by ``scattering_gains`` only. loss_policy:
    as the robot's, for ticks without a new uplink sample (the wave part).
    """

    qd: Vector = ()
    K1: Gain = 0.04
    K2: Gain = 0.4
    b: float = 0.04
    xc0: Vector = ()
    d1: float = 1.0
    d2: float = 1.0
    loss_policy: str = "zero"


@dataclass(frozen=True)
class EvaluationConfig:
    """How a run is judged: `converged` if at t_end |q − qd|∞ ≤ converge_tol
    and |q̇|∞ ≤ velocity_tol; `diverged` (and stopped) once |q|∞ exceeds
    divergence_limit or a state is not finite; `bounded` otherwise."""

    converge_tol: float = 0.01
    velocity_tol: float = 0.01
    divergence_limit: float = 2 * math.pi


@dataclass(frozen=True)
class Scenario:
    """A whole experiment: architecture, robot, controller, network, horizon."""

    name: str = "scenario"
    description: str = ""
    architecture: str = "scattering"
    t_end: float = 10.0
    dt: float = 0.001
    seed: int = 0
    robot: RobotConfig = field(default_factory=RobotConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    delay: DelaysConfig = field(default_factory=DelaysConfig)
    impairments: ImpairmentsConfig = field(default_factory=ImpairmentsConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)

    @property
    def steps(self) -> int:
        """Number of control ticks in [0, t_end)."""
        return int(round(self.t_end / self.dt))

    def to_dict(self) -> dict[str, Any]:
        """The scenario as plain data (for summary.json)."""
        return dataclasses.asdict(self)


PATH_KEYS = ("robot.urdf", "delay.T1.file", "delay.T2.file")


def load_scenario(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Load a scenario file and apply ``KEY=VALUE`` overrides (TOML values).

    Relative paths in the file are taken from the file's folder; relative
    paths in overrides from the working directory.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file") from None
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: not valid TOML: {err}") from None
    _resolve_paths(data, path.parent)
    for item in overrides:
        key, value = parse_override(item)
        if key in PATH_KEYS and isinstance(value, str):
            value = _resolved(value, Path.cwd())
        set_path(data, key, value)
    data.setdefault("name", path.stem)
    return validate(build(Scenario, data))


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Build and validate a scenario from plain data (tests, sweeps)."""
    return validate(build(Scenario, data))


def _resolved(value: str, base: Path) -> str:
    looks_like_path = value.endswith((".urdf", ".csv")) or "/" in value
    if not looks_like_path or Path(value).is_absolute():
        return value
    return str((base / value).resolve())


def _resolve_paths(data: dict[str, Any], base: Path) -> None:
    for key in PATH_KEYS:
        node: Any = data
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and isinstance(node.get(leaf), str):
            node[leaf] = _resolved(node[leaf], base)


def validate(s: Scenario) -> Scenario:
    """Check the values that the types alone do not; raise ScenarioError."""
    _require(s.architecture in ARCHITECTURES, "architecture", f"one of {ARCHITECTURES}")
    _require(math.isfinite(s.dt) and s.dt > 0, "dt", "a finite number > 0 s")
    _require(math.isfinite(s.t_end) and s.t_end > 0, "t_end", "a finite number > 0 s")
    _require(s.robot.substeps >= 1, "robot.substeps", ">= 1")
    _require(s.robot.integrator in INTEGRATORS, "robot.integrator", f"one of {INTEGRATORS}")
    _require(s.robot.damping >= 0, "robot.damping", ">= 0 N·m·s/rad")
    _require(s.robot.torque_limit > 0, "robot.torque_limit", "> 0 N·m")
    _require(
        s.robot.gravity_compensation in COMPENSATIONS,
        "robot.gravity_compensation",
        f"one of {COMPENSATIONS}",
    )
    c = s.controller
    _require(c.b > 0, "controller.b", "> 0 (the wave impedance)")
    for name in ("K1", "K2"):
        gains = getattr(c, name)
        values = gains if isinstance(gains, tuple) else (gains,)
        _require(all(g > 0 for g in values), f"controller.{name}", "> 0")
    _require(len(c.qd) > 0, "controller.qd", "a list of joint angles (rad)")
    for name in ("d1", "d2"):
        _require(0 < getattr(c, name) <= 1, f"controller.{name}", "in (0, 1]")
    for side, policy in (("robot", s.robot.loss_policy), ("controller", c.loss_policy)):
        _require(policy in LOSS_POLICIES, f"{side}.loss_policy", f"one of {LOSS_POLICIES}")
    _require(s.robot.watchdog > 0, "robot.watchdog", "> 0 s")
    for channel in ("T1", "T2"):
        _validate_delay(getattr(s.delay, channel), f"delay.{channel}")
        _validate_impairment(getattr(s.impairments, channel), f"impairments.{channel}")
    return s


def _validate_delay(d: DelayConfig, key: str) -> None:
    _require(d.kind in DELAY_KINDS, f"{key}.kind", f"one of {DELAY_KINDS}")
    for name in ("value", "offset", "amplitude", "frequency", "phase"):
        _require(math.isfinite(getattr(d, name)), f"{key}.{name}", "a finite number")
    if d.kind == "constant":
        _require(d.value >= 0, f"{key}.value", ">= 0 s (a delay cannot be negative)")
    elif d.kind == "sinusoid":
        _require(d.amplitude >= 0, f"{key}.amplitude", ">= 0 s")
        _require(d.frequency >= 0, f"{key}.frequency", ">= 0 Hz")
        _require(
            d.offset - d.amplitude >= 0,
            f"{key}.offset",
            f">= amplitude ({d.amplitude} s) so the delay is never negative",
        )
    elif d.kind == "random":
        _require(d.offset - abs(d.amplitude) >= 0, f"{key}.offset", ">= amplitude (never negative)")
        _require(0 <= d.rate < 1, f"{key}.rate", "in [0, 1) s/s (causal: Ṫ < 1)")
        _require(d.interval > 0, f"{key}.interval", "> 0 s")
    elif d.kind == "trace":
        _require(bool(d.file), f"{key}.file", "a CSV file of t,delay rows")


def _validate_impairment(m: ImpairmentConfig, key: str) -> None:
    ge = m.gilbert_elliott
    for name, value in (
        ("loss", m.loss),
        ("duplicate", m.duplicate),
        ("gilbert_elliott.p_enter_bad", ge.p_enter_bad),
        ("gilbert_elliott.p_leave_bad", ge.p_leave_bad),
        ("gilbert_elliott.loss_good", ge.loss_good),
        ("gilbert_elliott.loss_bad", ge.loss_bad),
    ):
        _require(0 <= value <= 1, f"{key}.{name}", "a probability in [0, 1]")
    _require(math.isfinite(m.jitter) and m.jitter >= 0, f"{key}.jitter", "a finite number >= 0 s")
    for i, window in enumerate(m.blackout):
        _require(window.end >= window.start >= 0, f"{key}.blackout[{i}]", "0 <= start <= end (s)")


def _require(ok: bool, key: str, expected: str) -> None:
    if not ok:
        raise ScenarioError(f"{key}: must be {expected}")
