"""``wavebed sim``: the blocks of a scenario wired together in one process.

The robot side, the controller side and the two netem links are built from
the scenario and stepped by the core loop (:mod:`wavebed.core.loop`) over
in-process channels: the same blocks and the same link as the split
processes, so every mode gives the same bits. The shipped blocks' ticks are
compiled (numba); :mod:`wavebed.native` runs them in a compiled loop, the same
bits faster (docs/decisions/0013-one-implementation-in-numba.md); ``engine`` chooses. A block that
raises mid-run ends it by an error, its ticks so far kept and the block named
by its scenario key (:func:`name_block`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from controller_side.node import make_block as make_controller
from netem.link import Link, link_report
from netem.loopback import LoopbackChannel
from netem.packet_log import TickLog
from robot_side.node import make_block as make_robot
from robot_side.robots import load_resolved
from wavebed.core.chunks import ChunkJoin, Columns, Journal
from wavebed.core.effective_delay import effective_delays
from wavebed.core.failure import BlockFailure
from wavebed.core.loop import run_loop
from wavebed.core.ports import SideBlock
from wavebed.core.run import EndedBy, RawRun
from wavebed.core.scenario import Scenario
from wavebed.core.stops import stops_raise
from wavebed.native.loop import Unavailable, run_compiled, unsupported


def simulate(
    scenario: Scenario,
    progress: Callable[[int, int], None] | None = None,
    journal: Path | None = None,
    engine: str = "auto",
) -> RawRun:
    """Run the scenario to t_end (or divergence) in one process.

    ``journal``: stream the signals to chunk files in this folder as the run
    goes (:class:`wavebed.core.chunks.Journal`: the run's ``journal``, its
    ``signals`` empty; the memory stays flat, docs/ARCHITECTURE.md "Streamed signals"); else every
    row stays in memory. Ctrl-C and SIGTERM (:mod:`wavebed.core.stops`): raised at
    once while the model and blocks are built (nothing ran), then taken between
    ticks; the ticks so far are the run."""
    with stops_raise():
        model, resolved = load_resolved(scenario)
        robot, controller = make_robot(resolved, model), make_controller(resolved)
        steps = scenario.steps
        uplink = channel_to(controller, Link.for_channel(scenario, "T1"), steps)
        downlink = channel_to(robot, Link.for_channel(scenario, "T2"), steps)
    channels = (("T1", uplink), ("T2", downlink))
    store = None if journal is None else Journal(journal)
    if store is not None:
        store.remove()  # what a killed run of the same folder left
    chunks = None if store is None else ChunkJoin(3, store.write, _extras(channels, scenario.dt))
    loop_args = (robot, controller, uplink, downlink, steps, scenario.dt)
    rest = (scenario.evaluation.divergence_limit, progress, chunks)
    why = "asked for" if engine == "python" else unsupported(robot, controller, (uplink, downlink))
    result = None
    try:
        if why:
            raise Unavailable(why)
        result, ran = run_compiled(*loop_args, *rest), "compiled"  # type: ignore[arg-type]
    except Unavailable as reason:
        if engine == "compiled":
            raise
        why = str(reason)
    if result is None:  # outside the handler: a block's error is not "during" it
        result, ran = run_loop(*loop_args, *rest), f"python ({why})"
    for _, ch in channels:
        ch.settle()
    network = {
        name: {**link_report(ch.link), "late": 0, "stale_dropped": ch.buffer.stale_dropped}
        for name, ch in channels
    }
    signals = dict(result.signals)  # + what each link decided (netem.packet_log)
    for name, ch in channels if store is None else ():
        signals |= TickLog.of(ch.link.log, result.rows).signals(name)
    diverged = result.ended_by == EndedBy.DIVERGED
    if result.failure is not None:
        result.failure.block = name_block(result.failure, scenario)
    return RawRun(
        signals,
        result.rows,
        diverged,
        result.wall_time_s,
        result.ended_by,
        resolved,
        network,
        journal=store,
        engine=ran,
        failure=result.failure,
    )


def name_block(failure: BlockFailure, scenario: Scenario) -> str:
    """The failed block as the scenario names it: ``controller.block examples.x:Y``
    (the key whose module is the innermost in the traceback, else the failed
    side's), or ``the shipped robot side`` for a block of wavebed's own."""
    keys = {
        "robot.block": scenario.robot.block,
        "controller.block": scenario.controller.block,
        "reference.block": scenario.reference.block,
    }
    modules = {spec.partition(":")[0]: key for key, spec in keys.items() if spec}
    for module in reversed(failure.modules()):
        if module in modules:
            key = modules[module]
            return f"{key} {keys[key]}"
    own = keys[f"{failure.side}.block"]
    return f"{failure.side}.block {own}" if own else f"the shipped {failure.side} side"


def _extras(channels, dt: float) -> Callable[[int, Columns], Columns]:
    """A streamed chunk's effective delays and links' decisions, the links' logs
    forgetting what the chunk holds."""

    def complete(first: int, chunk: Columns) -> Columns:
        rows = len(chunk["T1_send_tick"])
        out = effective_delays(chunk, dt, first)
        for name, ch in channels:
            ch.settle()  # the planned sends made so far, into the link's log
            out |= TickLog.of(ch.link.log, rows, first).signals(name)
            ch.link.log.forget_before(first + rows)
        return out

    return complete


def channel_to(receiver: SideBlock, link: Link, sends: int | None = None) -> LoopbackChannel:
    """The in-process channel into ``receiver``: its buffer has the widths the block
    declares; with ``sends``, the link's decisions for that many ticks are planned."""
    return LoopbackChannel(link, receiver.ports.received, receiver.ports.wave, sends)
