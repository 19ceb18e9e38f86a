"""Resolve a robot name or URDF path to a Pinocchio model, as users bring robots.

``omni`` is the shipped PHANToM Omni (``robot_side/urdf/phantom_omni.urdf``);
other names are looked up among the URDFs of the example-robot-data package
(``panda``, ``ur5``, ...; an unknown name lists them); anything ending in
``.urdf`` or containing a path separator is read as a file.

- Continuous joints (unbounded revolute, common in ROS URDFs; Pinocchio's
  RUBX with nq = 2, nv = 1) are read as revolute joints without position
  limits: the same dynamics in the joint angle, and q stays a plain vector.
- Only revolute, continuous and prismatic joints on a fixed base: a URDF with
  a floating, planar or spherical joint is refused at load, naming the joint
  (no robot the project ships or names has one).
- ``robot.lock_joints`` freezes joints by URDF name (Pinocchio's reduced
  model), each at 0 clipped into its limits; the rest are the scenario's joints.
- The URDF's position limits are checked for q0, qd and a ``[reference]``'s
  q_d(t) (its extremes: ``wavebed.core.reference.extreme_points``) at load
  (one line naming the joint); its effort limits are reported after a run when the
  motor torque exceeded them (:func:`effort_report`), and clamp the motor
  torque only when asked: ``robot.torque_limit = "urdf"`` (:func:`torque_limits`,
  the one place the limit is made per joint).
"""

from __future__ import annotations

import dataclasses
import functools
import sysconfig
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from robot_side.robot_defaults import joint_defaults
from robot_side.urdf_checks import check_physical, quiet_build
from wavebed.core.reference import extreme_points
from wavebed.core.resolved import ResolvedScenario, joint_vector, resolve
from wavebed.core.scenario import RobotConfig, Scenario
from wavebed.core.schema import ScenarioError
from wavebed.core.text_files import URDF_MAX_BYTES, read_text

if TYPE_CHECKING:  # imported where a model is built: urdf_path needs no Pinocchio (start-up)
    import pinocchio as pin

SHIPPED = {"omni": Path(__file__).parent / "urdf" / "phantom_omni.urdf"}
ERD_ALIASES = {"ur5": "ur5_robot", "ur3": "ur3_robot", "ur10": "ur10_robot"}
UNBOUNDED = 1e9  # rad: the position limits written for a continuous joint (none, really)


@dataclass(frozen=True)
class JointLimits:
    """The URDF's limits of the model's joints (velocity order): position lower
    and upper (rad or m; ±inf when the URDF has none, e.g. continuous) and
    effort (N·m or N; inf when none)."""

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    effort: np.ndarray


def example_robot_data_dir() -> Path:
    """Where the example-robot-data wheel put its robots (a cmeel prefix)."""
    for key in ("purelib", "platlib"):
        base = Path(sysconfig.get_paths()[key]) / "cmeel.prefix/share/example-robot-data/robots"
        if base.is_dir():
            return base
    raise ScenarioError("robot.urdf: example-robot-data is not installed")


def robot_names() -> list[str]:
    """Every robot name ``robot.urdf`` accepts (shipped, aliases, example-robot-data)."""
    erd = {p.stem for p in example_robot_data_dir().glob("*/urdf/*.urdf")}
    return [*SHIPPED, *sorted(ERD_ALIASES), *sorted(erd)]


def urdf_path(spec: str) -> Path:
    """The URDF file for a robot name or path; ScenarioError if there is none."""
    if spec in SHIPPED:
        return SHIPPED[spec]
    if spec.endswith(".urdf") or "/" in spec:
        path = Path(spec)
        if path.exists() and not path.is_file():
            raise ScenarioError(f"robot.urdf: {spec!r} is not a regular file")
        if not path.is_file():
            raise ScenarioError(f"robot.urdf: no such file {spec!r}")
        return path
    stem = ERD_ALIASES.get(spec, spec)
    matches = sorted(example_robot_data_dir().glob(f"*/urdf/{stem}.urdf"))
    if not matches:
        raise ScenarioError(
            f"robot.urdf: unknown robot {spec!r} (a path to a .urdf file, or one of: "
            f"{', '.join(robot_names())})"
        )
    return matches[0]


def load_model(spec: str, lock_joints: tuple[str, ...] = ()) -> pin.Model:
    """A Pinocchio model whose configuration is a plain joint-position vector."""
    path = urdf_path(spec)
    model = _read(path)
    return _locked(model, lock_joints, path.name) if lock_joints else model


def robot_model(robot: RobotConfig) -> pin.Model:
    """The model of a scenario's ``[robot]``: its URDF with its locked joints."""
    return load_model(robot.urdf, robot.lock_joints)


@functools.lru_cache(maxsize=16)
def _read_cached(path: Path, mtime: float) -> pin.Model:
    import pinocchio as pin

    text = read_text(path, URDF_MAX_BYTES, f"robot.urdf: cannot read {path}")
    try:
        root = ET.fromstring(text)
    except (ET.ParseError, ValueError) as err:  # ValueError: an encoding declaration
        raise ScenarioError(f"robot.urdf: cannot read {path}: {err}") from None
    check_physical(root, str(path))
    continuous = set(_continuous_to_revolute(root))
    xml = ET.tostring(root, encoding="unicode")
    model = quiet_build(lambda: pin.buildModelFromXML(xml), f"robot.urdf {path}")
    _vector_joints(model, path.name)
    for jid in range(1, model.njoints):
        if model.names[jid] in continuous:
            i = model.joints[jid].idx_q
            model.lowerPositionLimit[i], model.upperPositionLimit[i] = -np.inf, np.inf
    return model


def _vector_joints(model: pin.Model, name: str) -> None:
    """ScenarioError naming the first joint that is not revolute or prismatic on a
    fixed base (one q, integrated as q + v: what robot_side.rigid_body and the plant
    step; a floating, planar or spherical joint is not), or a model with no joint."""
    from robot_side.rigid_body import KINDS  # numba: imported where a model is built

    if model.nv == 0:
        raise ScenarioError(f"robot.urdf: {name} has no joint to control")
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        if joint.shortname() not in KINDS or joint.nq != 1 or joint.nv != 1:
            raise ScenarioError(
                f"robot.urdf: {name}: joint {model.names[jid]!r} is a {joint.shortname()}; "
                "only revolute, continuous and prismatic joints on a fixed base are supported"
            )


def _read(path: Path) -> pin.Model:
    """The URDF's model, read once per file version; a fresh copy (callers may own it)."""
    import pinocchio as pin

    return pin.Model(_read_cached(path.resolve(), path.stat().st_mtime))


def _continuous_to_revolute(root: ET.Element) -> list[str]:
    """Rewrite continuous joints as revolute ones (unbounded limits); their names."""
    names = []
    for joint in root.iter("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
        limit.set("lower", str(-UNBOUNDED))
        limit.set("upper", str(UNBOUNDED))
        names.append(joint.get("name", ""))
    return names


def _locked(model: pin.Model, lock: tuple[str, ...], urdf: str) -> pin.Model:
    """The reduced model with joints ``lock`` held at 0 (clipped into their limits)."""
    import pinocchio as pin

    movable = list(model.names[1:])
    unknown = [name for name in lock if name not in movable]
    if unknown:
        raise ScenarioError(
            f"robot.lock_joints: {urdf} has no joint {unknown[0]!r} (its joints: "
            f"{', '.join(movable)})"
        )
    if len(set(lock)) == len(movable):
        raise ScenarioError("robot.lock_joints: every joint locked, nothing left to control")
    reference = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
    ids = [model.getJointId(name) for name in dict.fromkeys(lock)]
    return pin.buildReducedModel(model, ids, reference)


def joint_names(model: pin.Model) -> tuple[str, ...]:
    """The names of the model's joints, in velocity order (the universe joint left out)."""
    return tuple(model.names[1:])


def joint_limits(model: pin.Model) -> JointLimits:
    """The URDF's limits of the model's joints; absent ones as ±inf."""
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    effort = np.array(model.effortLimit, dtype=float)
    none = np.finfo(float).max / 2  # Pinocchio's "no limit" is ±max float
    lower[lower <= -none], upper[upper >= none] = -np.inf, np.inf
    effort[(effort <= 0) | (effort >= none) | ~np.isfinite(effort)] = np.inf
    return JointLimits(joint_names(model), lower, upper, effort)


@functools.lru_cache(maxsize=16)
def robot_limits(robot: RobotConfig) -> JointLimits:
    """The limits of a scenario's robot (cached: the analysis asks once a run)."""
    return joint_limits(robot_model(robot))


def with_robot_defaults(scenario: Scenario, names: tuple[str, ...]) -> Scenario:
    """The scenario with the robot's defaults for its empty q0, qd and K2
    (:mod:`robot_side.robot_defaults`, by joint name)."""
    defaults = joint_defaults(scenario.robot.urdf, names)
    robot, controller = scenario.robot, scenario.controller
    if not robot.q0:
        robot = dataclasses.replace(robot, q0=tuple(d.q0 for d in defaults))
    if not controller.qd:
        controller = dataclasses.replace(controller, qd=tuple(d.qd for d in defaults))
    if controller.K2 == ():
        controller = dataclasses.replace(controller, K2=tuple(d.K2 for d in defaults))
    return dataclasses.replace(scenario, robot=robot, controller=controller)


def resolve_for_model(scenario: Scenario, model: pin.Model) -> ResolvedScenario:
    """The scenario resolved for this robot model (its joint count, names and
    defaults), q0 and qd checked against the URDF's position limits."""
    names = joint_names(model)
    if len(names) != model.nv:
        names = ()
    scenario = with_robot_defaults(scenario, names)
    _joint_counts_fit(scenario, model.nv, names)
    resolved = resolve(scenario, model.nv, names)
    limits = joint_limits(model)
    for key, values in (("robot.q0", resolved.q0), ("controller.qd", resolved.qd)):
        _within_limits(key, values, limits)
    key, points = extreme_points(resolved)  # q_d(t) of a [reference], where computable
    for t, values in points:
        _within_limits(f"{key} (t = {t:g} s)", values, limits)
    torque_limits(scenario.robot, model)  # "urdf" on a URDF without effort limits: at load
    return resolved


def torque_limits(robot: RobotConfig, model: pin.Model) -> np.ndarray:
    """The |motor torque| bound per joint (N·m; N for a prismatic joint; inf: none)
    from ``robot.torque_limit``: one number for every joint, one per joint, or
    ``"urdf"``, each joint's URDF effort limit (ScenarioError if a joint has none)."""
    limit = robot.torque_limit
    if limit == "urdf":
        limits = joint_limits(model)
        missing = [name for name, e in zip(limits.names, limits.effort, strict=True) if e == np.inf]
        if missing:
            raise ScenarioError(
                f'robot.torque_limit = "urdf": {Path(robot.urdf).name} has no effort limit for '
                f"{missing[0]} (give a number, or one per joint, in N·m)"
            )
        return limits.effort
    values = limit if isinstance(limit, tuple) else (float(limit),)
    return joint_vector(values, model.nv, "robot.torque_limit")


def _joint_counts_fit(scenario: Scenario, n: int, names: tuple[str, ...]) -> None:
    """Every per-joint list of the wrong length, named in one line."""
    r, c = scenario.robot, scenario.controller
    lists = {
        "robot.q0": r.q0,
        "robot.qdot0": r.qdot0,
        "robot.external_torque.torque": r.external_torque.torque,
        "controller.qd": c.qd,
        "controller.xc0": c.xc0,
        "controller.K1": c.K1 if isinstance(c.K1, tuple) else (),
        "controller.K2": c.K2 if isinstance(c.K2, tuple) else (),
        "robot.torque_limit": r.torque_limit if isinstance(r.torque_limit, tuple) else (),
    }
    wrong = {key: len(v) for key, v in lists.items() if len(v) not in (0, 1, n)}
    if len(wrong) == 1:
        ((key, got),) = wrong.items()
        raise ScenarioError(f"{key}: expected {n} values (one per joint), got {got}")
    if wrong:
        raise ScenarioError(
            f"{', '.join(wrong)}: expected {n} values each (one per joint of {r.urdf}), got "
            f"{', '.join(map(str, wrong.values()))}; give one value (every joint) or leave "
            "them empty (the robot's defaults)"
        )


def _within_limits(key: str, values: np.ndarray, limits: JointLimits) -> None:
    outside = np.nonzero((values < limits.lower) | (values > limits.upper))[0]
    if outside.size:
        j = int(outside[0])
        raise ScenarioError(
            f"{key}: {limits.names[j]} = {values[j]:g} is outside its URDF position limits "
            f"[{limits.lower[j]:g}, {limits.upper[j]:g}]"
        )


def load_resolved(scenario: Scenario) -> tuple[pin.Model, ResolvedScenario]:
    """The scenario's robot model, and the scenario resolved for it."""
    model = robot_model(scenario.robot)
    return model, resolve_for_model(scenario, model)


def effort_report(robot: RobotConfig, peak: np.ndarray) -> dict | None:
    """Joints whose |motor torque| exceeded the URDF's effort limit (summary.json).

    ``peak``: the run's peak |motor torque| per joint, N·m. Returns the limits, that peak
    and the joints over their limit (empty: none); None when the URDF cannot
    be read here (a merge on a host without the robot's file).
    """
    try:
        limits = robot_limits(robot)
    except ScenarioError:
        return None
    over = [name for name, p, e in zip(limits.names, peak, limits.effort, strict=True) if p > e]
    return {
        "effort_limits": [None if not np.isfinite(e) else float(e) for e in limits.effort],
        "peak_abs_torque": [float(p) for p in peak],
        "exceeded": over,
    }
