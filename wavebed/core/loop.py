"""The in-process loop: two side blocks and two channels, virtual time.

Tick k (t = k·dt): the robot takes the downlink Sample in use, sends its
uplink and advances its plant; the controller takes the uplink Sample in
use and sends its downlink (both are :class:`~wavebed.core.ports.SideBlock`).
Every channel delays by at least one tick, so the order of the two within
a tick does not matter, and the result is a pure function of the blocks and
channels: the same scenario gives the same bits (DESIGN §4, mode 1).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from wavebed.core.chunks import ChunkJoin
from wavebed.core.playout import PlayoutBuffer
from wavebed.core.ports import SideBlock
from wavebed.core.run import SEND_TICKS, EndedBy, effective_delays
from wavebed.core.signals import SignalLog

DIVERGENCE_CHECK_TICKS = 10  # every mode checks |q| this often (ticks)
PROGRESS_TICKS = 1000


class Channel(Protocol):
    """One direction between the blocks: ``send`` what a block sent; the
    receiver's ``buffer`` hands out the Sample in use."""

    buffer: PlayoutBuffer

    def send(self, tick: int, payload: np.ndarray) -> None: ...


@dataclass
class LoopResult:
    """The loop's output: signals of both sides, effective delays, how it ended."""

    signals: dict[str, np.ndarray]
    rows: int
    ended_by: EndedBy
    wall_time_s: float


def run_loop(
    robot: SideBlock,
    controller: SideBlock,
    uplink: Channel,
    downlink: Channel,
    steps: int,
    dt: float,
    divergence_limit: float,
    progress: Callable[[int, int], None] | None = None,
    chunks: ChunkJoin | None = None,
) -> LoopResult:
    """Step both blocks over their channels for ``steps`` ticks (or to divergence).

    ``chunks``: stream the logs to it (their chunks in order, DESIGN §3), and
    return no signals; else every row stays in memory."""
    robot_log, controller_log, used = logs = open_logs(robot, controller, steps, chunks)
    ended_by = EndedBy.FINISHED
    start = time.perf_counter()
    up_buffer, down_buffer = uplink.buffer, downlink.buffer
    try:
        for k in range(steps):
            down = down_buffer.take(k)
            robot_out = robot.step(k, down)
            uplink.send(k, robot_out.sent)
            up = up_buffer.take(k)
            controller_out = controller.step(k, up)
            downlink.send(k, controller_out.sent)
            robot_log.write(k, *robot_out.signals)
            controller_log.write(k, *controller_out.signals)
            used.write(k, up.send_tick, down.send_tick)
            if k % DIVERGENCE_CHECK_TICKS == 0 and (
                robot.diverged(divergence_limit) or controller.diverged(divergence_limit)
            ):
                ended_by = EndedBy.DIVERGED
                break
            if progress is not None and k % PROGRESS_TICKS == 0:
                progress(k, steps)
    except KeyboardInterrupt:
        ended_by = EndedBy.INTERRUPTED
    return loop_result(logs, chunks, ended_by, time.perf_counter() - start, dt)


def open_logs(
    robot: SideBlock, controller: SideBlock, steps: int, chunks: ChunkJoin | None
) -> tuple[SignalLog, SignalLog, SignalLog]:
    """The robot's, the controller's and the send ticks in use's logs (streamed to
    ``chunks`` when given)."""
    sinks = (None,) * 3 if chunks is None else tuple(chunks.sink(i) for i in range(3))
    return (
        SignalLog(steps, robot.ports.widths(), sinks[0]),
        SignalLog(steps, controller.ports.widths(), sinks[1]),
        SignalLog(steps, dict.fromkeys(SEND_TICKS, 0), sinks[2]),  # of the samples in use
    )


def loop_result(
    logs: tuple[SignalLog, ...], chunks: ChunkJoin | None, ended_by: EndedBy, wall: float, dt: float
) -> LoopResult:
    """The logs closed into the loop's result (streamed: no signals, the chunks finished)."""
    if chunks is not None:
        for log in logs:
            log.close()
        chunks.finish()
        return LoopResult({}, chunks.rows, ended_by, wall)
    rows = min(log.rows for log in logs)
    signals = {name: v[:rows] for log in logs for name, v in log.arrays().items()}
    return LoopResult(effective_delays(signals, dt), rows, ended_by, wall)
