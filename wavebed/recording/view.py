"""What a run looks like in Rerun: entity names, the default blueprint, the 3D robot.

Entities (timelines ``tick`` and ``time``):

- ``/robot/joint/<j>/{q,qdot,tau_s,tau_motor,v1,z1}``, ``/robot/energy/kinetic``
  (½q̇ᵀMq̇, J), ``/robot/energy/power`` (τsᵀq̇, W: into the channel),
  ``/robot/T2_effective`` (age of the z sample in use, s), ``/robot/packets/*``,
  ``/robot/arm/*`` (3D, ~50 Hz)
- ``/controller/joint/<j>/{v2,uc,yc,z2,xc|q_fb,qd}``, ``/controller/energy/spring``
  (½(x − qd)ᵀK2(x − qd) with the controller's x, J), ``/controller/energy/power``
  (ycᵀuc, W: out of the channel), ``/controller/T1_effective``, ``/controller/packets/*``
- ``/netem/T1|T2/{requested,applied}`` (T(t) at each packet's release tick, and
  release − send), ``/netem/T1|T2/packets/*`` (the link's counters), from the
  links' packet logs in every mode (:mod:`wavebed.recording.packets`)
- ``/energy/{S,spring,channel}``: the theorem's storage function and its terms
  (after the run, from ``signals.npz``).

The blueprint (one per run, sent by the process that knows the joint count):
per-joint q against q_d (and x_c or the received q), the torque to the robot,
the wave variables at both ends, the delays T1 and T2 (requested, per packet
and in use), the storage function with its terms, the power at both ends,
and a 3D view of the arm.

The arm: the shipped Omni URDF has no meshes, and Rerun's URDF loader then
logs only frames (nothing to see), so the links are drawn as line segments
between joint origins from Pinocchio's forward kinematics (``data.oMi``),
plus one segment to every fixed frame (the Omni's tip). Works for any URDF
the testbed loads, meshes or not.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import rerun as rr
import rerun.blueprint as rrb

from wavebed.core.resolved import ResolvedScenario

ROBOT = ("q", "qdot", "tau_s", "tau_motor", "v1", "z1")
CONTROLLER = ("v2", "uc", "yc", "z2", "xc", "q_fb", "qd")
ARM = "/robot/arm"
ARM_RATE_HZ = 50.0  # decimated rate of the 3D arm


def blueprint(n: int, feedback: bool) -> rrb.Blueprint:
    """The default layout for an n-joint run (``feedback``: position feedback)."""
    held = "q_fb" if feedback else "xc"
    joints = [
        rrb.TimeSeriesView(
            name=f"joint {j}: q vs q_d",
            contents=[
                f"/robot/joint/{j}/q",
                f"/controller/joint/{j}/qd",
                f"/controller/joint/{j}/{held}",
            ],
        )
        for j in range(n)
    ]
    joint_panel = rrb.Vertical(*joints) if n <= 4 else rrb.Tabs(*joints)
    waves = rrb.Tabs(
        _series("waves at the robot: v1, z1", "/robot/joint/*/v1", "/robot/joint/*/z1"),
        _series(
            "waves at the controller: v2, z2", "/controller/joint/*/v2", "/controller/joint/*/z2"
        ),
        _series("controller: uc, yc", "/controller/joint/*/uc", "/controller/joint/*/yc"),
    )
    delays = rrb.Tabs(
        _series("T1 robot → controller (s)", "/netem/T1/**", "/controller/T1_effective"),
        _series("T2 controller → robot (s)", "/netem/T2/**", "/robot/T2_effective"),
        _series("packets", "/netem/*/packets/**", "/robot/packets/**", "/controller/packets/**"),
    )
    energy = rrb.Tabs(
        _series(
            "storage S (J)", "/energy/**", "/robot/energy/kinetic", "/controller/energy/spring"
        ),
        _series("power (W)", "/robot/energy/power", "/controller/energy/power"),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="robot", origin=ARM),
                _series("torque to the robot (N·m)", "/robot/joint/*/tau_motor"),
                _series("τs (N·m)", "/robot/joint/*/tau_s"),
            ),
            joint_panel,
            rrb.Vertical(waves, delays, energy),
        ),
        collapse_panels=False,
    )


def _series(name: str, *contents: str) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(name=name, contents=list(contents))


def joint_columns(role: str, sig: dict[str, np.ndarray], names) -> dict[str, np.ndarray]:
    """``/<role>/joint/<j>/<name>`` for every per-joint signal of ``names`` in ``sig``."""
    return {
        f"/{role}/joint/{j}/{name}": sig[name][:, j]
        for name in names
        if name in sig
        for j in range(sig[name].shape[1])
    }


def robot_columns(sig: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    cols = joint_columns("robot", sig, ROBOT)
    cols["/robot/energy/kinetic"] = sig["kinetic_energy"]
    cols["/robot/energy/power"] = np.einsum("ij,ij->i", sig["tau_s"], sig["qdot"])
    cols["/robot/T2_effective"] = sig["T2_effective"]
    return cols


def controller_columns(
    sig: dict[str, np.ndarray], resolved: ResolvedScenario
) -> dict[str, np.ndarray]:
    rows, n = sig["uc"].shape
    qd, K2 = resolved.qd, resolved.K2
    held = sig["q_fb"] if "q_fb" in sig else sig["xc"]
    cols = joint_columns("controller", {**sig, "qd": np.broadcast_to(qd, (rows, n))}, CONTROLLER)
    cols["/controller/energy/spring"] = 0.5 * np.sum(K2 * np.square(held - qd), axis=1)
    cols["/controller/energy/power"] = np.einsum("ij,ij->i", sig["yc"], sig["uc"])
    cols["/controller/T1_effective"] = sig["T1_effective"]
    return cols


def analysis_columns(sig: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {
        "/energy/S": sig["S"],
        "/energy/spring": sig["spring_energy"],
        "/energy/channel": sig["channel_energy"],
    }


def send_layout(rec, resolved: ResolvedScenario, model: pin.Model) -> Arm:
    """The blueprint, series names and the arm's static parts; returns the Arm."""
    feedback = resolved.scenario.architecture == "position_feedback"
    rec.send_blueprint(blueprint(model.nv, feedback))
    for j in range(model.nv):
        for name in ("q", "qd", "q_fb" if feedback else "xc"):
            role = "robot" if name == "q" else "controller"
            grey = [150, 150, 150] if name == "qd" else None
            style = rr.SeriesLines(names=f"{name} (joint {j})", colors=grey)
            rec.log(f"/{role}/joint/{j}/{name}", style, static=True)
    arm = Arm(model)
    arm.log_static(rec, resolved.qd)
    return arm


class Arm:
    """Line segments of the arm from joint angles (forward kinematics)."""

    def __init__(self, model: pin.Model):
        self.model, self.data = model, model.createData()
        self.pairs = [(int(model.parents[i]), i) for i in range(1, model.njoints)]
        self.tips = [
            (int(f.parentJoint), fid)
            for fid, f in enumerate(model.frames)
            if f.type == pin.FrameType.FIXED_JOINT
        ]
        lengths = [np.linalg.norm(p.translation) for p in model.jointPlacements]
        lengths += [np.linalg.norm(model.frames[f].placement.translation) for _, f in self.tips]
        self.radius = 0.02 * max(float(sum(lengths)), 0.1)  # link thickness ~2 % of reach

    def segments(self, q: np.ndarray) -> np.ndarray:
        """(segments, 2, 3) world positions for one configuration."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        ends = [(data.oMi[a].translation, data.oMi[b].translation) for a, b in self.pairs]
        ends += [(data.oMi[j].translation, data.oMf[f].translation) for j, f in self.tips]
        return np.array(ends)

    def log_static(self, rec: rr.RecordingStream, qd: np.ndarray) -> None:
        """Axes convention (z up, as Pinocchio) and the set point q_d as a grey ghost."""
        rec.log(ARM, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log(
            f"{ARM}/target",
            rr.LineStrips3D(
                self.segments(qd), radii=self.radius / 3, colors=[150, 150, 150], labels="q_d"
            ),
            static=True,
        )

    def batches(self, ticks: np.ndarray, dt: float, q: np.ndarray) -> list[tuple[str, list, Any]]:
        """(entity, indexes, columns) for ``send_columns``: links and joints at ``ticks``."""
        if not len(ticks):
            return []
        strips = np.stack([self.segments(row) for row in q])  # (rows, segments, 2, 3)
        rows, count = strips.shape[:2]
        indexes = [
            rr.TimeColumn("tick", sequence=ticks),
            rr.TimeColumn("time", duration=ticks * dt),
        ]
        links = rr.LineStrips3D.columns(strips=strips.reshape(rows * count, 2, 3))
        joints = rr.Points3D.columns(positions=strips[:, :, 1, :].reshape(rows * count, 3))
        return [
            (f"{ARM}/links", indexes, links.partition([count] * rows)),
            (f"{ARM}/joints", indexes, joints.partition([count] * rows)),
        ]

    def send(self, rec: rr.RecordingStream, ticks: np.ndarray, dt: float, q: np.ndarray) -> None:
        """The arm at each of ``ticks`` (rows of ``q``), one column batch per entity."""
        for entity, indexes, columns in self.batches(ticks, dt, q):
            rec.send_columns(entity, indexes, columns)


def arm_ticks(first: int, stop: int, dt: float) -> np.ndarray:
    """The ticks in [first, stop) at which the arm is drawn (~50 Hz)."""
    every = max(1, round(1.0 / (ARM_RATE_HZ * dt)))
    start = -(-first // every) * every
    return np.arange(start, stop, every)
