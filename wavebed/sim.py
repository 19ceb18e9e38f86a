"""The in-process runner: both sides and both channels in one loop, virtual time.

Tick k (t = k·dt): the robot reads the downlink sample in use, sends its
uplink and advances its plant; the controller reads the uplink sample in
use and sends its downlink. Every channel delays by at least one tick, so
the order of the two within a tick does not matter, and the result is a
pure function of the scenario: the same scenario gives the same bits.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from controller_side.side import ControllerSide
from netem.channel import Channel
from netem.link import Link, link_report
from robot_side.robots import load_model
from robot_side.side import RobotSide
from wavebed.config import Scenario
from wavebed.messages import downlink_width, uplink_width, wave_width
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
    ended_by: str  # finished | diverged | interrupted | peer lost | error
    model: pin.Model
    network: dict = field(default_factory=dict)  # per channel: link counters and late


def simulate(scenario: Scenario, progress=None) -> RawRun:
    """Run the scenario to t_end (or divergence) in one process."""
    model = load_model(scenario.robot.urdf)
    n, arch, dt = model.nv, scenario.architecture, scenario.dt
    robot, controller = RobotSide(scenario, model), ControllerSide(scenario, n)
    waves = wave_width(arch, n)
    uplink = Channel(Link.for_channel(scenario, "T1"), uplink_width(arch, n), waves)
    downlink = Channel(Link.for_channel(scenario, "T2"), downlink_width(arch, n), waves)
    steps = scenario.steps
    robot_log = SignalLog(steps, robot.widths())
    controller_log = SignalLog(steps, controller.widths())
    used = np.zeros((steps, 2), dtype=np.int64)  # send tick of the sample in use
    limit = scenario.evaluation.divergence_limit
    ended_by = "finished"
    start = time.perf_counter()
    up_buffer, down_buffer = uplink.buffer, downlink.buffer
    try:
        for k in range(steps):
            sample = down_buffer.take(k)
            uplink.send(k, robot.step(k, sample, down_buffer.fresh, down_buffer.unused_energy))
            sample = up_buffer.take(k)
            downlink.send(k, controller.step(k, sample, up_buffer.fresh, up_buffer.unused_energy))
            robot_log.write(k, *robot.signals)
            controller_log.write(k, *controller.signals)
            used[k] = up_buffer.send_tick, down_buffer.send_tick
            if k % DIVERGENCE_CHECK_TICKS == 0 and robot.diverged(limit):
                ended_by = "diverged"
                break
            if progress is not None and k % PROGRESS_TICKS == 0:
                progress(k, steps)
    except KeyboardInterrupt:
        ended_by = "interrupted"
    wall = time.perf_counter() - start
    rows = min(robot_log.rows, controller_log.rows)
    signals = {
        name: values[:rows]
        for name, values in {**robot_log.arrays(), **controller_log.arrays()}.items()
    }
    signals["T1_effective"] = _effective_delay(used[:rows, 0], dt)
    signals["T2_effective"] = _effective_delay(used[:rows, 1], dt)
    network = {
        "T1": {**link_report(uplink.link), "late": 0, "stale_dropped": up_buffer.stale_dropped},
        "T2": {**link_report(downlink.link), "late": 0, "stale_dropped": down_buffer.stale_dropped},
    }
    return RawRun(signals, rows, ended_by == "diverged", wall, ended_by, model, network)


def _effective_delay(sent: np.ndarray, dt: float) -> np.ndarray:
    """(tick − send tick of the sample in use)·dt, s; NaN while nothing had arrived."""
    return np.where(sent < 0, np.nan, (np.arange(sent.shape[0]) - sent) * dt)
