"""One session, one result: the parts of a split run merged (docs/ARCHITECTURE.md "Ending and
results").

The robot and the controller each write ``<role>.npz`` (their signals and
the send tick of the sample used each tick) and ``<role>.json`` (their
report); the proxy writes ``netem.json`` and ``netem.chunks/`` (what its links
decided for every packet: the energy in flight reads it). Merged, they give the same files
as ``wavebed sim`` (``summary.json``, ``signals.npz``, ``figure.png``).
Parts are matched by their ``session`` (split/results/parts.py); parts of two
sessions are never mixed, and exactly one process writes the result (the
``merge.lock`` it creates with ``O_EXCL``). Three ways in:

- :func:`merge_when_complete`, a node at its end (two terminals, Docker):
  when both sides' *final* reports of its session are in its ``--out``, it
  takes the lock, waits up to :data:`NETEM_WAIT_S` for the proxy's report
  of the session, and merges (without the proxy's counters if none came,
  and the summary says so). Whichever process completes the set merges.
- :func:`merge_launched`, ``wavebed run`` once every child has exited:
  the session of the sides' reports; a checkpoint counts, its process is gone.
- :func:`merge_folders`, ``wavebed merge DIR...``: parts written on
  different hosts (the robot's in one folder, the controller's in another,
  ``netem.json`` in either), into ``--out``.

The scenario is the one in the sides' reports (they must agree), so a
merge needs no scenario file and gives the same bits wherever it runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from netem.delay import CHANNELS, scenario_delay
from netem.packet_chunks import PacketStream, packet_journal
from wavebed.analysis.results import write_run
from wavebed.core.chunks import JOURNAL, Columns, Journal, aligned
from wavebed.core.resolved import resolve
from wavebed.core.run import EndedBy, RawRun, effective_delay
from wavebed.core.scenario import Scenario
from wavebed.core.scenario_load import scenario_from_dict
from wavebed.split.protocol.handshake import flatten
from wavebed.split.results.parts import (
    LOCK,
    SIDES,
    USED,
    OutInUse,
    Part,
    claim_out,
    packets_folder,
    parts_by_session,
    read_part,
    take_lock,
)

NETEM_WAIT_S = 2.0  # how long the merger waits for the proxy's report
POLL_S = 0.05
# how a run ended, the most telling first: one side's error stops the other
# ("interrupted"), and a lost peer says more than the checkpoint it left
ENDED_BY_ORDER = (EndedBy.ERROR, EndedBy.PEER_LOST, EndedBy.INTERRUPTED, EndedBy.DIVERGED)


class MergeError(RuntimeError):
    """The parts cannot make one result (none complete, several, or disagreeing)."""


@dataclass(frozen=True)
class Session:
    """The parts of one session: both sides', and the proxy's if it came."""

    id: str
    robot: Part
    controller: Part
    netem: Part | None = None

    @property
    def sides(self) -> tuple[Part, Part]:
        return self.robot, self.controller


def merge_when_complete(
    out: Path, session: str | None, netem_wait_s: float = NETEM_WAIT_S, figure: bool = True
) -> dict[str, Any] | None:
    """A node's merge at its end: the summary if this process merged, else None."""
    if session is None:
        return None
    robot, controller = (read_part(out, role) for role in SIDES)
    if not all(p is not None and p.session == session and p.final for p in (robot, controller)):
        return None  # a side is still running (or in another folder): its end merges
    assert robot is not None and controller is not None
    if not take_lock(out, session):
        return None  # another process of the session merges
    netem = wait_for_netem(out, session, netem_wait_s)
    return write_session(out, Session(session, robot, controller, netem), figure)


def merge_launched(out: Path, figure: bool = True) -> dict[str, Any] | None:
    """``wavebed run``'s merge, every child gone: the sides' session, checkpoints too."""
    robot, controller = (read_part(out, role) for role in SIDES)
    if robot is None or controller is None or robot.session is None:
        return None
    if robot.session != controller.session or not take_lock(out, robot.session):
        return None
    netem = read_part(out, "netem")
    netem = netem if netem is not None and netem.session == robot.session else None
    return write_session(out, Session(robot.session, robot, controller, netem), figure)


def merge_folders(
    folders: list[Path], out: Path, force: bool = False, figure: bool = True
) -> dict[str, Any]:
    """``wavebed merge``: the one session with both sides' parts in ``folders``, into ``out``."""
    session = find_session(folders)
    claim_out(out, force, session.id)
    out.mkdir(parents=True, exist_ok=True)
    if not take_lock(out, session.id):
        if not force:
            raise OutInUse(
                f"--out {out}: session {session.id} is merged there already ({LOCK}); "
                "add --force to merge it again"
            )
        (out / LOCK).unlink(missing_ok=True)
        take_lock(out, session.id)
    return write_session(out, session, figure=figure)


def find_session(folders: list[Path]) -> Session:
    """The single session of which both sides' parts are in ``folders``."""
    sessions = parts_by_session(folders)
    complete = {s: p for s, p in sessions.items() if all(r in p for r in SIDES)}
    if len(complete) != 1:
        found = "; ".join(
            f"session {s}: {', '.join(f'{r} in {p.folder}' for r, p in parts.items())}"
            for s, parts in sessions.items()
        )
        what = "no session has" if not complete else f"{len(complete)} sessions have"
        raise MergeError(
            f"{what} both the robot's and the controller's part in "
            f"{', '.join(map(str, folders))} ({found or 'no parts found'})"
        )
    (session_id, parts), *_ = complete.items()
    return Session(session_id, parts["robot"], parts["controller"], parts.get("netem"))


def wait_for_netem(out: Path, session: str, wait_s: float) -> Part | None:
    """The proxy's report of ``session`` in ``out``, waited for up to ``wait_s``."""
    deadline = time.monotonic() + wait_s
    while True:
        part = read_part(out, "netem")
        if part is not None and part.session == session:
            return part
        if time.monotonic() >= deadline:
            return None
        time.sleep(POLL_S)


def write_session(out: Path, session: Session, figure: bool = True) -> dict[str, Any]:
    """Merge the parts of ``session`` into ``out``'s result files; return the summary."""
    scenario = session_scenario(session)
    reports = {p.role: _without_scenario(p.report) for p in session.sides}
    reports["netem"] = session.netem.report if session.netem is not None else {}
    packets = packets_folder(session.netem.folder) if session.netem is not None else None
    raw = streamed_run(out, scenario, session, reports, packets)
    extra = {**summary_fields(session, scenario), "split": reports}
    return write_run(out, raw, figure=figure, extra=extra)


def session_scenario(session: Session) -> Scenario:
    """The scenario both sides ran (from their reports); MergeError if they differ."""
    configs = [p.report.get("scenario") for p in session.sides]
    robot_config, controller_config = configs
    if not isinstance(robot_config, dict) or not isinstance(controller_config, dict):
        raise MergeError(f"session {session.id}: a side's report has no scenario")
    robot, controller = flatten(robot_config), flatten(controller_config)
    keys = robot.keys() | controller.keys()
    differ = sorted(k for k in keys if robot.get(k) != controller.get(k))
    if differ:
        raise MergeError(
            f"session {session.id}: the robot and the controller ran different scenarios "
            f"({', '.join(differ)})"
        )
    return scenario_from_dict(robot_config)


def streamed_run(
    out: Path,
    scenario: Scenario,
    session: Session,
    reports: dict[str, dict[str, Any]],
    packets: Path | None = None,
) -> RawRun:
    """The two sides' chunks joined tick by tick into a journal of the run in
    ``out`` (one chunk of each side in memory at a time), cut to the ticks both
    saved, with the proxy's per-packet logs (``netem.chunks/``, read alongside;
    without them the energy in flight is NaN): the raw run that ``write_run``
    analyses chunk by chunk."""
    journal = Journal(out / JOURNAL)
    journal.remove()  # what an interrupted merge left
    streams = {
        ch: PacketStream(None if packets is None else packet_journal(packets, ch))
        for ch in CHANNELS
    }
    rows, joints = 0, 0
    for first, (robot, controller) in aligned([p.signals for p in session.sides]):
        journal.write(first, merged_chunk(scenario.dt, first, robot, controller, streams))
        rows, joints = first + len(robot["q"]), robot["q"].shape[1]
    wall = max(reports[r].get("wall_time_s", 0.0) for r in SIDES)
    ended_by = merged_ended_by(session)
    names = reports["robot"].get("joint_names") or ()  # the URDF's, from the robot
    resolved = resolve(scenario, joints, names if len(names) == joints else ())
    diverged = ended_by == EndedBy.DIVERGED
    network = split_network(reports)
    return RawRun({}, rows, diverged, wall, ended_by, resolved, network, journal=journal)


def merged_chunk(
    dt: float, first: int, robot: Columns, controller: Columns, streams: dict[str, PacketStream]
) -> Columns:
    """Rows [first, first + n) of the run: both sides' signals, the effective
    delays from the send ticks each used, what the links decided per send tick."""
    rows = len(robot["q"])
    chunk = {k: v for k, v in {**robot, **controller}.items() if k != USED}
    chunk["T1_effective"] = effective_delay(controller[USED], dt, first)
    chunk["T2_effective"] = effective_delay(robot[USED], dt, first)
    for channel, stream in streams.items():  # no log: the energy in flight is unknown
        chunk |= stream.tick_log(rows, first).signals(channel)
    return chunk


def merged_ended_by(session: Session) -> EndedBy:
    """How the run ended, from what the sides said; a checkpoint's word does not count:
    a side known only by its checkpoint died (killed), and one the proxy lost
    (``netem.json``: peer lost) stalled, so unless a side failed on its own the
    run lost a peer, whatever the survivor says."""
    said = {_ended_by(p.report) for p in session.sides if p.final}
    lost = session.netem is not None and _ended_by(session.netem.report) == EndedBy.PEER_LOST
    if EndedBy.ERROR not in said and (lost or not all(p.final for p in session.sides)):
        return EndedBy.PEER_LOST  # the proxy lost a side: the session was not whole
    for ended in ENDED_BY_ORDER:
        if ended in said:
            return ended
    return EndedBy.FINISHED


def summary_fields(session: Session, scenario: Scenario) -> dict[str, Any]:
    """What a split summary adds: session, mode, merge completeness, real-time honesty."""
    mode = session.robot.report.get("mode", "virtual")
    fields: dict[str, Any] = {
        "session": session.id,
        "mode": mode,
        "merge": {
            "netem_report": session.netem is not None,
            "checkpoints": [p.role for p in session.sides if not p.final],
        },
    }
    if mode == "realtime":
        reports = {p.role: p.report for p in session.sides}
        packets = None if session.netem is None else packets_folder(session.netem.folder)
        fields["realtime"] = realtime_fields(list(reports.values()), arrivals(reports, packets))
    return fields


RECEIVES = {"robot": "T2", "controller": "T1"}  # the channel a side receives on
PEER_OF = {"robot": "controller", "controller": "robot"}


def arrivals(
    reports: dict[str, dict[str, Any]], packets: Path | None
) -> dict[str, dict[str, int]] | None:
    """Per side: the copies the proxy's links released for its ticks (``due``, from
    the packet log) and those it received for them (``received``: all it received
    but those still held for later ticks at its end). None without the packet log."""
    if packets is None or not packets.is_dir():
        return None
    found = {}
    for role, channel in RECEIVES.items():
        ticks = int(reports[role].get("ticks") or 0)
        due, logged = 0, 0  # copies released for its ticks; send ticks the proxy saw
        for _, columns in packet_journal(packets, channel).chunks():
            due += int((columns["released"] < ticks).sum())
            logged = max(logged, int(columns["sent"].max(initial=-1)) + 1)
        # the samples the sender made that never reached the proxy (a stalled sender
        # lost by it, a stopped proxy): virtual time would have had each from tick s + 1
        sender = int(reports[PEER_OF[role]].get("ticks") or 0)
        due += max(0, min(sender, ticks - 1) - logged)
        report = reports[role]
        received = int(report.get("packets_received") or 0)
        received -= int(report.get("packets_unreleased") or 0)
        found[role] = {"due": due, "received": received}
    return found


def realtime_fields(
    reports: list[dict[str, Any]], arrived: dict[str, dict[str, int]] | None = None
) -> dict[str, Any]:
    """Late packets, packets that never came, deadline misses, and whether the run
    equals virtual time.

    A sample that reached its receiver before its release tick is used at
    exactly the tick virtual time uses it (docs/ARCHITECTURE.md "Time and delay"), so the run equals
    the virtual-time run bit for bit when no packet was late and every copy the
    links released for a side's ticks reached it (``arrived``, see
    :func:`arrivals`; a starved loop or a stalled proxy forwards too late or
    never, and the side then counts nothing late). Without the proxy's packet
    log that cannot be told: ``equals_virtual_time`` is None.
    """
    late = sum(int(r.get("packets_late") or 0) for r in reports)
    firsts = [r["first_late_tick"] for r in reports if r.get("first_late_tick") is not None]
    misses = sum(int(r.get("timing", {}).get("deadline_misses") or 0) for r in reports)
    fields: dict[str, Any] = {
        "late_packets": late,
        "first_late_tick": min(firsts, default=None),
        "deadline_misses": misses,
    }
    if arrived is None:
        return fields | {"missing_packets": None, "arrivals": None, "equals_virtual_time": None}
    missing = sum(max(0, a["due"] - a["received"]) for a in arrived.values())
    return fields | {
        "missing_packets": missing,
        "arrivals": arrived,
        "equals_virtual_time": late == 0 and missing == 0,
    }


def split_network(reports: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per channel: the proxy's link counters and the receiver's late count."""
    directions = reports.get("netem", {}).get("directions", {})
    pairs = (("T1", "robot", "controller"), ("T2", "controller", "robot"))
    return {
        channel: {
            **directions.get(f"{sender}->{receiver}", {}),
            "late": reports[receiver].get("packets_late"),
            "stale_dropped": reports[receiver].get("stale_dropped"),
        }
        for channel, sender, receiver in pairs
    }


def _ended_by(report: dict[str, Any]) -> EndedBy:
    try:
        return EndedBy(str(report.get("ended_by")))
    except ValueError:
        return EndedBy.ERROR


def _without_scenario(report: dict[str, Any]) -> dict[str, Any]:
    """A report for the summary (which has the scenario once, as ``config``)."""
    return {k: v for k, v in report.items() if k != "scenario"}


def proxy_wait_s(scenario: Scenario) -> float:
    """How long a merging side waits for the proxy's parts: the real-time proxy
    forwards what is still in flight (up to the longest delay), then saves."""
    longest = max(scenario_delay(scenario, ch).max_delay for ch in CHANNELS)
    return longest + NETEM_WAIT_S
