"""The in-process loop on the compiled tick (docs/decisions/0002-compiled-tick.md).

:func:`run_compiled` is :func:`wavebed.core.loop.run_loop` for the shipped
blocks over planned loopback channels, with the ticks run by the kernel
(``tick_kernel.cpp``) at most :data:`SEGMENT` at a time, each call sized by
the wall time the last one took to return within about :data:`SEGMENT_S`
(one tick a call when a tick costs more): between two calls the signals go
into the same logs (whole or streamed), the channels' sends are counted,
progress is shown and Ctrl-C or SIGTERM is taken (:mod:`wavebed.core.stops`).
The kernel is built from the blocks themselves (their gains, limits and
state as constructed), so it runs exactly what the Python loop would;
:func:`unsupported` names what it does not run (then ``wavebed sim`` steps
the Python blocks).
"""

from __future__ import annotations

import ctypes
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from controller_side.side import ControllerSide
from netem.loopback import LoopbackChannel
from robot_side.gravity import ExactGravity, NoCompensation, Paper36Gravity
from robot_side.plant import Plant
from robot_side.rk4_scalar import vector_joints
from robot_side.side import RobotSide
from wavebed.core.chunks import ChunkJoin
from wavebed.core.failure import BlockFailure
from wavebed.core.loop import DIVERGENCE_CHECK_TICKS, PROGRESS_TICKS, LoopResult, loop_result
from wavebed.core.loop import open_logs as open_loop_logs
from wavebed.core.reference import ReferenceFeed
from wavebed.core.run import EndedBy
from wavebed.core.stops import check_stop
from wavebed.native.kernel import ADDRESS, KernelConfig, Unavailable, load, pointer

SEGMENT = 1000  # ticks a kernel call at most (~7 ms of wall time at 1 substep, the Omni)
SEGMENT_S = 0.05  # s a kernel call aims at: a signal waits at most about this long
ARCHITECTURES = {"direct": 0, "scattering": 1, "scattering_gains": 2, "position_feedback": 3}
LOSS_POLICIES = {"zero": 0, "hold": 1, "passive_hold": 2}
GRAVITY = {NoCompensation: 0, ExactGravity: 1, Paper36Gravity: 2}
ROBOT_SIGNALS = (
    "q",
    "qdot",
    "tau_s",
    "tau_motor",
    "z1",
    "v1",
    "kinetic_energy",
    "fresh",
    "safe_mode",
)
CONTROLLER_SIGNALS = (("v2", "uc", "yc", "z2", "xc"), ("v2", "uc", "yc", "z2", "q_fb"))


def unsupported(robot: object, controller: object, channels: tuple[object, ...]) -> str:
    """'' when the kernel runs these blocks and channels exactly, else why it does not."""
    if type(robot) is not RobotSide:
        return "the robot side is a block of your own"
    if type(_inner(controller)) is not ControllerSide:
        return "the controller side is a block of your own"
    plant = robot.plant
    if type(plant) is not Plant or plant.integrator != "rk4":
        return "the plant is not the shipped RK4 plant"
    if not vector_joints(plant.model):
        return "a joint's configuration is not a plain vector (q + v)"
    if type(robot.compensation) not in GRAVITY:
        return "the gravity compensation is a block of your own"
    if not all(isinstance(ch, LoopbackChannel) and ch.plan is not None for ch in channels):
        return "a channel's sends are not planned up front"
    return ""


def _inner(controller: Any) -> Any:
    """The controller block behind a reference q_d(t) (ReferenceFeed), or the block itself."""
    return controller.controller if type(controller) is ReferenceFeed else controller


def kernel_config(
    robot: RobotSide, feed: ControllerSide | ReferenceFeed, divergence_limit: float
) -> tuple[KernelConfig, dict[str, np.ndarray]]:
    """The kernel's config from the blocks, and the arrays it points to (keep them alive)."""
    controller: ControllerSide = _inner(feed)
    plant, wave, compensation = robot.plant, robot.wave.impedance, robot.compensation
    if wave.root != controller.wave.impedance.root:
        raise Unavailable("the two wave ends have different impedances")
    arrays = {
        "K1": controller.wave.K1,
        "K2": controller.state.K2,
        "qd": controller.state.qd,
        "inv_gain": controller.wave.inv_gain,
        "xc0": controller.state.xc,
        "q0": plant.q,
        "v0": plant.v,
        "limit": robot.limit,
        "push": robot.external.push,
    }
    arrays = {
        k: np.ascontiguousarray(np.broadcast_to(v, (robot.n,)), float) for k, v in arrays.items()
    }
    push = robot.external
    paper = compensation if isinstance(compensation, Paper36Gravity) else None
    config = KernelConfig(
        n=robot.n,
        architecture=ARCHITECTURES[robot.architecture],
        substeps=plant.substeps,
        gravity=GRAVITY[type(compensation)],
        robot_loss=LOSS_POLICIES[robot.loss.policy],
        controller_loss=LOSS_POLICIES[controller.loss.policy],
        limited=int(robot.limited),
        push_active=int(push.active),
        follows_reference=int(feed is not controller),
        push_first=push.first,
        push_last=push.last,
        watchdog_ticks=robot.watchdog_ticks,
        divergence_every=DIVERGENCE_CHECK_TICKS,
        dt=controller.dt,
        h=plant.h,
        damping=plant.damping,
        b=wave.b,
        root=wave.root,
        d1=controller.d1,
        d2=robot.d2,
        forearm=paper.forearm if paper else 0.0,
        upper_arm=paper.upper_arm if paper else 0.0,
        divergence_limit=divergence_limit,
        **{k: pointer(v) for k, v in arrays.items()},
    )
    return config, arrays


def run_compiled(
    robot: RobotSide,
    controller: ControllerSide | ReferenceFeed,
    uplink: LoopbackChannel,
    downlink: LoopbackChannel,
    steps: int,
    dt: float,
    divergence_limit: float,
    progress: Callable[[int, int], None] | None = None,
    chunks: ChunkJoin | None = None,
) -> LoopResult:
    """:func:`wavebed.core.loop.run_loop`, the ticks compiled (Unavailable if the kernel
    is not built or does not reproduce this model's dynamics)."""
    names = robot.ports.names, controller.ports.names
    follows = type(controller) is ReferenceFeed  # its signals end with q_d, the kernel's input
    if names[0] != ROBOT_SIGNALS or names[1][: len(names[1]) - follows] not in CONTROLLER_SIGNALS:
        raise Unavailable(f"the blocks' signals are not the kernel's: {names}")
    library = load()
    dynamics = library.dynamics(robot.plant.model)
    config, keep = kernel_config(robot, controller, divergence_limit)
    lib = library.lib
    handle = lib.wb_kernel_new(ctypes.byref(config), dynamics.handle)
    logs = open_loop_logs(robot, controller, steps, chunks)
    segment = [[np.empty((SEGMENT, w) if w else SEGMENT) for w in log.widths] for log in logs]
    columns = (ADDRESS * sum(map(len, segment)))(*(pointer(c) for cs in segment for c in cs))
    diverged, ended_by, start = ctypes.c_int32(0), EndedBy.FINISHED, time.perf_counter()
    failure, k, size = None, 0, 1
    try:
        while k < steps:
            check_stop()  # a safe point: between two kernel calls
            up, down = uplink.planned(k, k + size), downlink.planned(k, k + size)
            count = min(len(up[0]), len(down[0])) - 1
            plans = (pointer(p) for p in (*up, *down))
            if follows:  # q_d(k·dt) of each tick, as ReferenceFeed.step sets it
                count, failure = _reference(controller, segment[1][-1], k, count)  # type: ignore[arg-type]
            called, rows = time.perf_counter(), 0
            if count:
                rows = lib.wb_kernel_run(handle, k, count, *plans, columns, ctypes.byref(diverged))
            size = next_size(rows, time.perf_counter() - called)
            for ch in (uplink, downlink):  # before the logs: a full chunk settles the links
                ch.made(k + rows)
            _write(logs, segment, k, rows)
            for tick in range(-(-k // PROGRESS_TICKS) * PROGRESS_TICKS, k + rows, PROGRESS_TICKS):
                if progress is not None:
                    progress(tick, steps)
            k += rows
            if diverged.value:
                ended_by = EndedBy.DIVERGED
                break
            if failure is not None:
                ended_by = EndedBy.ERROR
                break
    except KeyboardInterrupt:
        ended_by = EndedBy.INTERRUPTED
    finally:
        _hand_back(lib, handle, robot, controller, (uplink, downlink))
        lib.wb_kernel_free(handle)
        del keep
    result = loop_result(logs, chunks, ended_by, time.perf_counter() - start, dt)
    result.failure = failure
    return result


def next_size(rows: int, elapsed: float) -> int:
    """Ticks for the next kernel call: what returns in about SEGMENT_S at the pace of
    the last call (``rows`` ticks in ``elapsed`` s), at most 4x more, 1 to SEGMENT."""
    if rows <= 0:
        return 1
    aim = rows * SEGMENT_S / elapsed if elapsed > 0 else SEGMENT
    return max(1, min(SEGMENT, 4 * rows, int(aim)))


def _reference(feed: ReferenceFeed, qd: np.ndarray, first: int, count: int):
    """q_d of ticks first … first + count − 1 into ``qd``; (ticks computed, None), or up
    to the tick whose reference raised and its BlockFailure (the controller side's)."""
    at, step = feed.reference.at, feed.dt
    for i in range(count):
        try:
            qd[i] = at((first + i) * step)
        except Exception as err:
            return i, BlockFailure("controller", first + i, err, step)
    return count, None


def _write(logs, segment: list[list[np.ndarray]], first: int, rows: int) -> None:
    """Rows first … first + rows − 1 of the segment into the logs, split where a
    streamed log's chunk ends: each chunk is handed over by every log in turn, as
    the tick-by-tick loop does (wavebed.core.chunks.ChunkJoin)."""
    size, a = logs[0].size, first
    while a < first + rows:
        b = min(first + rows, (a // size + 1) * size)
        for log, columns in zip(logs, segment, strict=True):
            log.write_block(a, [c[a - first : b - first] for c in columns])
        a = b


def _hand_back(lib, handle, robot: RobotSide, feed, channels) -> None:
    """The kernel's end state into the blocks and the receivers' buffers' counters, as
    the Python loop would leave them."""
    q, v, xc = (np.zeros(robot.n) for _ in range(3))
    lib.wb_kernel_state(handle, pointer(q), pointer(v), pointer(xc))
    robot.plant.q, robot.plant.v, _inner(feed).state.xc = q, v, xc
    robot.rejected_commands = int(lib.wb_kernel_rejected_commands(handle))
    for is_uplink, channel in zip((1, 0), channels, strict=True):
        channel.buffer.stale_dropped = int(lib.wb_kernel_stale_dropped(handle, is_uplink))
