"""The in-process loop: two side blocks and two channels, virtual time.

Tick k (t = k·dt): the robot takes the downlink Sample in use, sends its
uplink and advances its plant; the controller takes the uplink Sample in
use and sends its downlink (both are :class:`~wavebed.core.ports.SideBlock`).
Every channel delays by at least one tick, so the order of the two within
a tick does not matter, and the result is a pure function of the blocks and
channels: the same scenario gives the same bits (docs/ARCHITECTURE.md "The three modes").

Ctrl-C and SIGTERM (:mod:`wavebed.core.stops`) end the loop at a tick's
edge (a safe point), or at once inside a block (a region); an exception of a block ends it with
``ended_by = error`` and a :class:`~wavebed.core.failure.BlockFailure`: in
both cases the logs hold every tick before, whole.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from wavebed.core.chunks import ChunkJoin
from wavebed.core.effective_delay import SEND_TICKS, effective_delays
from wavebed.core.failure import BlockFailure, check_sent
from wavebed.core.playout import PlayoutBuffer
from wavebed.core.ports import SideBlock
from wavebed.core.run import EndedBy
from wavebed.core.signals import SignalLog
from wavebed.core.stops import STOPS

DIVERGENCE_CHECK_TICKS = 10  # every mode checks |q| this often (ticks)
PROGRESS_TICKS = 1000


class Channel(Protocol):
    """One direction between the blocks: ``send`` what a block sent; the
    receiver's ``buffer`` hands out the Sample in use."""

    buffer: PlayoutBuffer

    def send(self, tick: int, payload: np.ndarray) -> None: ...


@dataclass
class LoopResult:
    """The loop's output: signals of both sides, effective delays, how it ended
    (``failure``: the block's exception when it ended by an error)."""

    signals: dict[str, np.ndarray]
    rows: int
    ended_by: EndedBy
    wall_time_s: float
    failure: BlockFailure | None = None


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

    ``chunks``: stream the logs to it (their chunks in order, docs/ARCHITECTURE.md "Streamed
    signals"), and return no signals; else every row stays in memory. A stop ends it (module
    doc; without :func:`wavebed.core.stops.handling`, a Ctrl-C raised anywhere too)."""
    logs = open_logs(robot, controller, steps, chunks)
    ended_by, failure, start = EndedBy.FINISHED, None, time.perf_counter()
    state = [ROBOT, 0]  # the side stepping (a failure is its), the tick
    depth = STOPS.depth  # the blocks' regions are left as they were, whatever ends them
    try:
        ended_by = _ticks(
            robot,
            controller,
            uplink,
            downlink,
            steps,
            divergence_limit,
            progress,
            logs,
            state,
        )
    except KeyboardInterrupt:
        ended_by = EndedBy.INTERRUPTED
    except Exception as err:
        if interrupted(err):
            ended_by = EndedBy.INTERRUPTED
        else:
            ended_by = EndedBy.ERROR
            failure = BlockFailure(SIDES[state[0]], state[1], err, dt)
    finally:
        STOPS.depth = depth
    if failure is not None:
        _keep_whole_rows(logs)
    result = loop_result(logs, chunks, ended_by, time.perf_counter() - start, dt)
    result.failure = failure
    return result


def interrupted(err: BaseException) -> bool:
    """A stop raised while compiled code returned (numba's SystemError "returned a result
    with an exception set", the Stop its cause): the stop, not a failure of the block."""
    return isinstance(err, SystemError) and isinstance(err.__cause__, KeyboardInterrupt)


ROBOT, CONTROLLER = 0, 1
SIDES = ("robot", "controller")


def _ticks(robot, controller, uplink, downlink, steps, limit, progress, logs, state):
    """The ticks themselves; ``state``: [the side stepping, the tick] for a failure.
    Each tick starts at a safe point; the blocks step in a region (``stops.depth``:
    :class:`wavebed.core.stops.stops_raise`, inlined: a tick is a few µs)."""
    stops = STOPS
    robot_log, controller_log, used = logs
    up_buffer, down_buffer = uplink.buffer, downlink.buffer
    robot_sent, controller_sent = robot.ports.sent, controller.ports.sent
    for k in range(steps):
        if stops.received is not None:
            stops.raise_if_due()
        state[:] = ROBOT, k
        stops.depth += 1
        down = down_buffer.take(k)
        robot_out = robot.step(k, down)
        if robot_out.sent.shape != (robot_sent,):
            check_sent(robot_out.sent, robot_sent)
        uplink.send(k, robot_out.sent)
        state[0] = CONTROLLER
        up = up_buffer.take(k)
        controller_out = controller.step(k, up)
        if controller_out.sent.shape != (controller_sent,):
            check_sent(controller_out.sent, controller_sent)
        downlink.send(k, controller_out.sent)
        stops.depth -= 1
        state[0] = ROBOT
        robot_log.write(k, *robot_out.signals)
        state[0] = CONTROLLER
        controller_log.write(k, *controller_out.signals)
        used.write(k, up.send_tick, down.send_tick)
        if k % DIVERGENCE_CHECK_TICKS == 0:
            stops.depth += 1
            state[0] = ROBOT
            diverged = robot.diverged(limit)
            state[0] = CONTROLLER
            diverged = diverged or controller.diverged(limit)
            stops.depth -= 1
            if diverged:
                return EndedBy.DIVERGED
        if progress is not None and k % PROGRESS_TICKS == 0:
            progress(k, steps)
    return EndedBy.FINISHED


def _keep_whole_rows(logs: tuple[SignalLog, ...]) -> None:
    """After a failure: each log's pending rows flushed, or dropped when a block's
    signals no longer fit (the result keeps the rows every log holds)."""
    for log in logs:
        with contextlib.suppress(Exception):  # the failure is reported; these rows lost
            log.flush()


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
    arrays = [log.arrays() for log in logs]  # flushed first
    rows = min(log.flushed for log in logs)
    signals = {name: v[:rows] for columns in arrays for name, v in columns.items()}
    return LoopResult(effective_delays(signals, dt), rows, ended_by, wall)
