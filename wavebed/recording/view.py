"""What a run looks like in Rerun: the default layout, one name and colour per series.

The layout (docs/ARCHITECTURE.md "Rerun") fills a 1920×1080 screen: side panels collapsed, four
columns of equal width (``COLUMN_SHARES``), each a stack of views with the
row shares in ``ROWS``. Every view lists its entities by full path (Rerun's
entity path filters accept no ``*`` but a trailing ``/**``), so a view shows
exactly what its title says:

1. the robot in 3D (:mod:`.arm`), the torque to the robot τ, and τs (N·m)
2. per joint: q, q_d and x_c (or q(t − T1) with position feedback), rad
3. the waves at the robot (v1, z1) and at the controller (v2, z2), uc and
   yc, the power at both ends (W)
4. the delays T1 and T2 (requested, applied per packet, in use; s), the
   link's packet counters (losses, duplicates, reorders), in split runs the
   receivers' (late, rejected), the storage S (J)

A legend lists at most ``LEGEND_MAX`` series (more would cover the plot:
a robot of 6 joints has 12 waves in a view); a view with more hides it and
says "hover a line for its name" in its title. The 3D view's camera follows
the robot's size (``camera``).

``send_layout`` sends the blueprint and every series' name and colour
(``SeriesLines``, static); the entities are in :mod:`.columns`,
:mod:`.packets` and :mod:`.arm`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from wavebed.core.resolved import ResolvedScenario
from wavebed.recording.arm import Arm

Color = tuple[int, int, int]
# Tableau 10: distinct hues, all saturated enough to tell from the grey grid
PALETTE: tuple[Color, ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (23, 190, 207),
    (227, 119, 194),
    (188, 189, 34),
)
GREY: Color = (160, 160, 160)
COLUMN_SHARES = (1.0, 1.0, 1.0, 1.0)
COUNTERS = ("dropped", "duplicated", "reordered")  # the link's; sent/forwarded: streams panel
LEGEND_MAX = 8  # series a legend lists in a view of one row share (more would hide the plot)
EYE_DIRECTION = np.array((0.32, -0.33, 0.16)) / 0.4866  # from the arm, unit: front right, above
EYE_DISTANCE = 1.6  # × the arm's size (its joints' extent at q = 0, at least MIN_SIZE)
MIN_SIZE = 0.3  # m
SIDE_COUNTERS = ("late", "rejected")  # a receiver's


@dataclass(frozen=True)
class Series:
    path: str
    name: str
    color: Color


@dataclass(frozen=True)
class Plot:
    """A time-series view: its title (with units) and its series."""

    title: str
    series: tuple[Series, ...]
    legend: rrb.components.Corner2D = rrb.components.Corner2D.RightBottom

    @property
    def contents(self) -> list[str]:
        return [s.path for s in self.series]


@dataclass(frozen=True)
class Layout:
    """The default views, column by column: (view, row share); the 3D view is ``None``."""

    columns: tuple[tuple[tuple[Plot | None, float], ...], ...]

    def plots(self) -> list[Plot]:
        return [view for column in self.columns for view, _ in column if view is not None]


def layout(joint_names: tuple[str, ...], feedback: bool, live: bool) -> Layout:
    """The default views of a run with these joints (``feedback``: position feedback;
    ``live``: a split run, with the side nodes' packet counters)."""
    names = joint_names
    per_joint = [(_joint_plot(j, name, feedback), 1.0) for j, name in enumerate(names)]
    return Layout(
        (
            (
                (None, 2.0),
                (_per_joint("torque to the robot τ (N·m)", "robot", "tau_motor", "τ", names), 1.0),
                (_per_joint("τs at the robot, eq. (4) (N·m)", "robot", "tau_s", "τs", names), 1.0),
            ),
            tuple(per_joint),
            (
                (_waves("waves at the robot v1, z1 (√W)", "robot", "v1", "z1", names), 1.0),
                (
                    _waves("waves at the controller v2, z2 (√W)", "controller", "v2", "z2", names),
                    1.0,
                ),
                (_waves("controller uc (rad/s), yc (N·m)", "controller", "uc", "yc", names), 1.0),
                (_power_plot(), 1.0),
            ),
            (
                (_delay_plot("T1", "robot → controller", "controller"), 1.0),
                (_delay_plot("T2", "controller → robot", "robot"), 1.0),
                (_packets_plot(), 1.0),
                *(((_receivers_plot(), 1.0),) if live else ()),
                (_storage_plot(), 1.0),
            ),
        )
    )


def _joint_plot(j: int, name: str, feedback: bool) -> Plot:
    held = (
        Series(f"/controller/joint/{j}/q_fb", "q(t − T1)", PALETTE[1])
        if feedback
        else Series(f"/controller/joint/{j}/xc", "x_c", PALETTE[1])
    )
    return Plot(
        f"{name}: q, q_d (rad)",
        (
            Series(f"/robot/joint/{j}/q", "q", PALETTE[0]),
            held,
            Series(f"/controller/joint/{j}/qd", "q_d", GREY),
        ),
    )


def _per_joint(title: str, role: str, signal: str, label: str, names: tuple[str, ...]) -> Plot:
    return Plot(
        title,
        tuple(
            Series(f"/{role}/joint/{j}/{signal}", f"{label} {name}", _color(j))
            for j, name in enumerate(names)
        ),
    )


def _waves(title: str, role: str, first: str, second: str, names: tuple[str, ...]) -> Plot:
    return Plot(
        title,
        tuple(
            Series(f"/{role}/joint/{j}/{signal}", f"{signal} {name}", _color(2 * j + k))
            for j, name in enumerate(names)
            for k, signal in enumerate((first, second))
        ),
    )


def _delay_plot(channel: str, direction: str, receiver: str) -> Plot:
    return Plot(
        f"{channel} {direction} (s)",
        (
            Series(f"/netem/{channel}/requested", f"{channel} requested", PALETTE[0]),
            Series(f"/netem/{channel}/applied", f"{channel} applied per packet", PALETTE[1]),
            Series(f"/{receiver}/{channel}_effective", f"{channel} in use", PALETTE[2]),
        ),
        rrb.components.Corner2D.LeftTop,
    )


def _packets_plot() -> Plot:
    link = [
        Series(f"/netem/{ch}/packets/{name}", f"{ch} {name}", _color(2 * i + k))
        for i, name in enumerate(COUNTERS)
        for k, ch in enumerate(("T1", "T2"))
    ]
    return Plot("packets lost, duplicated, reordered in the link (count)", tuple(link))


def _receivers_plot() -> Plot:
    """Split runs: what the side nodes counted (late, rejected: failed the MAC or replayed)."""
    side = [
        Series(f"/{role}/packets/{name}", f"{role} {name}", _color(6 + 2 * i + k))
        for i, name in enumerate(SIDE_COUNTERS)
        for k, role in enumerate(("controller", "robot"))
    ]
    return Plot("packets late, rejected at the receivers (count)", tuple(side))


def _storage_plot() -> Plot:
    return Plot(
        "storage S and its terms (J)",
        (
            Series("/energy/S", "S", PALETTE[3]),
            Series("/robot/energy/kinetic", "kinetic ½q̇ᵀMq̇", PALETTE[0]),
            Series("/energy/spring", "spring ½(q−q_d)ᵀK2(q−q_d)", PALETTE[2]),
            Series("/energy/channel", "in the channel", PALETTE[4]),
            Series("/controller/energy/spring", "spring seen by the controller", PALETTE[1]),
        ),
        rrb.components.Corner2D.RightTop,
    )


def _power_plot() -> Plot:
    return Plot(
        "power at the ends (W)",
        (
            Series("/robot/energy/power", "robot τsᵀq̇", PALETTE[0]),
            Series("/controller/energy/power", "controller ycᵀuc", PALETTE[1]),
        ),
    )


def _color(i: int) -> Color:
    return PALETTE[i % len(PALETTE)]


def blueprint(plan: Layout, arm_contents: list[str], eye: rrb.EyeControls3D) -> rrb.Blueprint:
    """The layout as a Rerun blueprint: panels collapsed, paused, timeline ``time``
    (``arm_contents``: the 3D view's entity filter, ``Arm.contents``; ``eye``: its camera)."""
    columns = [
        rrb.Vertical(
            *[_view(v, arm_contents, eye) for v, _ in column], row_shares=[s for _, s in column]
        )
        for column in plan.columns
    ]
    return rrb.Blueprint(
        rrb.Horizontal(*columns, column_shares=list(COLUMN_SHARES)),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline="time", play_state="paused"),
        auto_layout=False,
        auto_views=False,
    )


def _view(plot: Plot | None, arm_contents: list[str], eye: rrb.EyeControls3D) -> rrb.View:
    if plot is None:
        return rrb.Spatial3DView(
            name="robot (q_d: grey ghost)", origin="/", contents=arm_contents, eye_controls=eye
        )
    name = plot.title
    shown = len(plot.series) <= LEGEND_MAX  # else the legend would cover the plot
    if not shown:
        name = f"{name[:-1]}; hover a line for its name)" if name.endswith(")") else name
    return rrb.TimeSeriesView(
        name=name,
        contents=plot.contents,
        plot_legend=rrb.PlotLegend(corner=plot.legend, visible=shown),
    )


def camera(model) -> rrb.EyeControls3D:
    """A camera that frames the arm: aimed at the middle of its joints at q = 0, from the
    front right above, at a distance proportional to their extent (Pinocchio ``model``)."""
    import pinocchio as pin

    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    joints = np.array([data.oMi[i].translation for i in range(model.njoints)])
    low, high = joints.min(axis=0), joints.max(axis=0)
    size = max(float(np.linalg.norm(high - low)), MIN_SIZE)
    target = (low + high) / 2
    position = target + EYE_DISTANCE * size * EYE_DIRECTION
    return rrb.EyeControls3D(position=tuple(position), look_target=tuple(target), eye_up=(0, 0, 1))


def send_layout(rec, resolved: ResolvedScenario, live: bool) -> Arm:
    """The blueprint, every series' name and colour, the arm's static parts; returns the Arm.

    ``live``: a split run, whose side nodes also count late and rejected packets.
    """
    from robot_side.robots import robot_model, urdf_path

    spec = resolved.scenario.robot.urdf
    model = robot_model(resolved.scenario.robot)
    joint_names = resolved.joint_names  # the model's (locked joints left out)
    feedback = resolved.scenario.architecture == "position_feedback"
    plan = layout(joint_names, feedback, live)
    arm = Arm(urdf_path(spec), joint_names)
    rec.send_blueprint(blueprint(plan, arm.contents, camera(model)))
    for plot in plan.plots():
        for series in plot.series:
            style = rr.SeriesLines(names=series.name, colors=[series.color])
            rec.log(series.path, style, static=True)
    arm.log_static(rec, np.asarray(resolved.qd))
    return arm
