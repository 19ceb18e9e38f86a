"""The work of a tick and of a run, bounded before the run starts.

A tick advances the plant by ``robot.substeps`` RK4 steps of the robot's
dynamics; a step costs about :data:`JOINT_STEP_S` per joint (measured on the
2-core machine, the compiled tick: 6.9 µs a step for the Omni's 3 joints,
20.8 µs for the Panda's 9; the Python blocks ~3x that). Two bounds follow:

- a tick of at most :data:`TICK_JOINT_STEPS` joint-steps (~0.23 s compiled):
  the compiled loop takes Ctrl-C and SIGTERM between two kernel calls of at
  least one tick, so one tick must stay well under a second for a signal to
  be honoured within 1 s;
- a run of at most :data:`RUN_JOINT_STEPS` joint-steps (~6 h compiled): past
  that a run's estimate is refused in one line rather than started.
"""

from __future__ import annotations

import math

from wavebed.core.schema import ScenarioError

JOINT_STEP_S = 2.3e-6  # s per joint per RK4 step, compiled (measured, module doc)
TICK_JOINT_STEPS = 100_000  # substeps × joints in one tick
RUN_JOINT_STEPS = 1e10  # ticks × substeps × joints in one run


def check_work(substeps: int, joints: int, ticks: int | None) -> None:
    """ScenarioError naming ``robot.substeps`` (and ``t_end``) when a tick or the run
    (``ticks``; None: until stopped) would cost more than the bounds (module doc)."""
    per_tick = substeps * joints
    if per_tick > TICK_JOINT_STEPS:
        most = TICK_JOINT_STEPS // joints
        raise ScenarioError(
            f"robot.substeps: {substeps} substeps x {joints} joints = {per_tick} joint-steps "
            f"a tick, about {per_tick * JOINT_STEP_S:.2g} s; at most {TICK_JOINT_STEPS} "
            f"(robot.substeps <= {most} for this robot), so that Ctrl-C and SIGTERM are "
            "honoured within 1 s"
        )
    if ticks is None:
        return
    total = ticks * per_tick
    if total > RUN_JOINT_STEPS:
        raise ScenarioError(
            f"t_end, robot.substeps: {ticks} ticks x {substeps} substeps x {joints} joints = "
            f"{total:.3g} joint-steps, about {_duration(total * JOINT_STEP_S)} of physics; "
            f"at most {RUN_JOINT_STEPS:.0e} (~{_duration(RUN_JOINT_STEPS * JOINT_STEP_S)}): "
            "shorten t_end or lower robot.substeps"
        )


def _duration(seconds: float) -> str:
    """``42 s``, ``17 min`` or ``6.4 h``."""
    if seconds < 120:
        return f"{math.ceil(seconds)} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
