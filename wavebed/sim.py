"""The in-process runner: both sides and both channels in one loop, virtual time.

Tick k (t = k·dt): the robot reads the downlink sample in use, sends its
uplink and advances its plant; the controller reads the uplink sample in
use and sends its downlink. Every channel delays by at least one tick, so
the order of the two within a tick does not matter, and the result is a
pure function of the scenario: the same scenario gives the same bits.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from controller_side.side import ControllerSide
from netem.channel import Channel
from netem.delay import make_delay
from robot_side.robots import load_model
from robot_side.side import RobotSide
from wavebed.config import Scenario
from wavebed.messages import downlink_width, uplink_width
from wavebed.signals import SignalLog

DIVERGENCE_CHECK_TICKS = 10
PROGRESS_TICKS = 1000


@dataclass
class RawRun:
    """What a run produced before analysis: per-tick signals and its cost."""

    signals: dict[str, np.ndarray]
    steps: int
    diverged: bool
    wall_time_s: float
    ended_by: str  # finished | diverged | interrupted
    model: pin.Model


def simulate(scenario: Scenario, progress=None) -> RawRun:
    """Run the scenario to t_end (or divergence) in one process."""
    model = load_model(scenario.robot.urdf)
    n, arch, dt = model.nv, scenario.architecture, scenario.dt
    robot, controller = RobotSide(scenario, model), ControllerSide(scenario, n)
    uplink = Channel(make_delay(scenario.delay.T1, "T1"), dt, uplink_width(arch, n))
    downlink = Channel(make_delay(scenario.delay.T2, "T2"), dt, downlink_width(arch, n))
    ages = np.zeros(2)
    steps = scenario.steps
    robot_log = SignalLog(steps, robot.signals())
    controller_log = SignalLog(steps, controller.signals())
    age_log = SignalLog(steps, {"ages": ages})
    limit = scenario.evaluation.divergence_limit
    ended_by = "finished"
    start = time.perf_counter()
    try:
        for k in range(steps):
            uplink.send(k, robot.step(k, downlink.receive(k)))
            downlink.send(k, controller.step(k, uplink.receive(k)))
            ages[0] = k - uplink.buffer.send_tick
            ages[1] = k - downlink.buffer.send_tick
            robot_log.write(k)
            controller_log.write(k)
            age_log.write(k)
            if k % DIVERGENCE_CHECK_TICKS == 0 and robot.diverged(limit):
                ended_by = "diverged"
                break
            if progress is not None and k % PROGRESS_TICKS == 0:
                progress(k, steps)
    except KeyboardInterrupt:
        ended_by = "interrupted"
    wall = time.perf_counter() - start
    rows = min(robot_log.rows, controller_log.rows, age_log.rows)
    signals = {
        name: values[:rows]
        for name, values in {**robot_log.arrays(), **controller_log.arrays()}.items()
    }
    signals["T1_effective"], signals["T2_effective"] = _ages_to_delays(age_log, dt, rows)
    return RawRun(signals, rows, ended_by == "diverged", wall, ended_by, model)


def _ages_to_delays(log: SignalLog, dt: float, rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Effective delays (s) from receiver ages; NaN while nothing had arrived."""
    ages = log.arrays()["ages"][:rows]
    ages = np.where(ages > np.arange(rows)[:, None], np.nan, ages)
    return ages[:, 0] * dt, ages[:, 1] * dt
