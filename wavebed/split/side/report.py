"""What a side node writes: ``<role>.chunks/`` (signals), ``<role>.json`` (report), status lines.

A side's signals go to disk as they are made, so its memory does not grow
with the run (docs/ARCHITECTURE.md "Streamed signals"): every :func:`checkpoint_rows` ticks (5 s of
ticks) the segment of rows just completed is one chunk of ``<role>.chunks/``
(:class:`wavebed.core.chunks.Journal`), with a report (``final: False``),
written off the tick loop (:mod:`wavebed.split.results.checkpoints`), and the log
forgets it. A killed process leaves every chunk written before. The final
save writes the last rows and the final report; the merge reads the chunks
of both sides together (:func:`wavebed.core.chunks.aligned`). A chunk that cannot be written
ends the run at the next checkpoint, or at the end makes it an error, said
once: the result would miss rows.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any, Protocol

from wavebed.core.files import atomic_write
from wavebed.core.playout import PlayoutBuffer
from wavebed.core.run import EndedBy
from wavebed.core.scenario import Scenario
from wavebed.core.signals import SignalLog
from wavebed.split.protocol.handshake import hex_id
from wavebed.split.realtime.tick_timing import TickTiming
from wavebed.split.results.checkpoints import Checkpoints
from wavebed.split.session.console import say
from wavebed.split.session.options import NodeOptions
from wavebed.split.side.inbox import SideStats

CHECKPOINT_S = 5.0  # a chunk of signals (and a report) every 5 s of ticks


class ReportedSide(Protocol):
    """What a side's report reads of its node (:class:`wavebed.split.side.node.SideNode`);
    ``ended_by`` it may also set (a chunk that could not be written: an error)."""

    role: str
    options: NodeOptions
    scenario: Scenario
    scenario_dict: dict[str, Any]
    session: int | None
    ended_by: EndedBy
    error: str | None
    log: SignalLog
    checkpoints: Checkpoints
    recorder: Any
    stop_at: int
    joint_names: tuple[str, ...]
    wall_time_s: float
    ended_at: float | None
    stats: SideStats
    buffer: PlayoutBuffer
    timing: TickTiming
    scheduling: dict[str, Any] | None
    status: Callable[[], str]

    @property
    def clock_offset(self) -> dict[str, Any] | None: ...


def checkpoint_rows(dt: float) -> int:
    """Rows per chunk of a side's signals: 5 s of ticks."""
    return max(1, round(CHECKPOINT_S / dt))


def save(node: ReportedSide, final: bool = True) -> dict[str, Any]:
    """Queue the rows completed since the last chunk (whole segments of the
    log, no copy) and the report (a checkpoint); at the end (``final``) write
    the rest, wait for every chunk, then the final report. Returns the report."""
    out, log, checkpoints = node.options.out, node.log, node.checkpoints
    rows = min(log.rows, node.stop_at)
    first = checkpoints.rows
    stop = rows if final else first + (rows - first) // log.size * log.size
    if not final:  # the writer thread encodes the report (a fresh dict: a snapshot)
        content = report(node, rows, final, saved=stop)
        checkpoints.put(first, log.between(first, stop), out / f"{node.role}.json", content)
        sent = rows if node.recorder is None else node.recorder.sent
        log.forget_before(min(stop, sent))
        return content
    try:
        checkpoints.put(first, log.between(first, stop))
        checkpoints.close()  # every chunk on disk before the final report counts them
    except OSError as err:
        node.ended_by = EndedBy.ERROR  # the result misses rows: never a silent success
        say(
            f"{node.role}: its signals could not be saved after tick "
            f"{checkpoints.saved} ({err}); the result ends there"
        )
    content = report(node, rows, final, saved=checkpoints.saved)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / f"{node.role}.json", json.dumps(content, indent=2).encode())
    return content


def report(node: ReportedSide, rows: int, final: bool = True, saved: int = 0) -> dict[str, Any]:
    """The side's ``<role>.json`` (the merge reads ``session``, ``final`` and ``scenario``);
    ``saved``: the ticks its chunks hold once the report is on disk."""
    stats = node.stats
    content: dict[str, Any] = {
        "role": node.role,
        "run": node.options.run,
        "session": None if node.session is None else hex_id(node.session),
        "final": final,
        "scenario": node.scenario_dict,
        "mode": node.options.mode,
        "ended_by": str(node.ended_by),
        "error": node.error,  # ended by an error: what failed, one line
        "ticks": rows,
        "ticks_saved": saved,
        "rows_in_memory": node.log.rows - node.log.first_resident,  # bounded: 2 chunks or so
        "joint_names": list(node.joint_names),
        "wall_time_s": node.wall_time_s,
        "ended_at": node.ended_at,
        "packets_received": stats.received,
        "packets_unreleased": node.buffer.pending,  # received for ticks after its last
        "packets_late": stats.late,
        "first_late_tick": stats.first_late_tick,
        "packets_rejected": dict(stats.rejected),
        "stale_dropped": node.buffer.stale_dropped,
        "peer_end_tick": stats.peer_end,
    }
    if node.options.mode == "realtime":
        content["timing"] = node.timing.report(percentiles=final)
        content["scheduling"] = node.scheduling
        content["clock_offset"] = node.clock_offset
    return content


def status_line(node: ReportedSide, k: int) -> str:
    """One line a second in real time: time, the block's status, delay, packets, and the
    deadline misses so far (ticks begun after the next one was due)."""
    dt, send = node.scenario.dt, node.buffer.send_tick
    delay = "n/a" if send < 0 else f"{(k - send) * dt * 1e3:.0f} ms"
    return (
        f"{node.role} t={k * dt:6.2f} s {node.status()} delay in use {delay} "
        f"rx {node.stats.received} late {node.stats.late} misses {node.timing.misses}"
    )
