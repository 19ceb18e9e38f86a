"""The verdict on one interrupted case: its outcome, and every broken promise in it.

The promises (docs/guide/exit-codes.md, docs/guide/results.md "Outputs",
docs/guide/live-runs.md "Split processes over Zenoh"): no process
outlives the case; the documented exit code, and each node's code matches how
its report says it ended; no traceback anywhere; a result that ``wavebed
merge`` reads whenever both sides ticked and left a part, or, before the first
tick, no result and a one-line reason; the ticks saved equal the ticks run (to
the end, or to the last checkpoint of a SIGKILLed side); no stray temporary
file; the bits of a virtual-time result (and of a real-time one that says it
equals virtual time) those of the uninterrupted ``wavebed sim``.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tests.split import campaign_truth as truth
from tests.split.campaign_facts import (
    SIDES,
    TRACEBACK,
    Folder,
    child_codes,
    lines,
    merge_again,
    tracebacks,
)

CHECKPOINT = truth.CHECKPOINT
OUR_FRAME = re.compile(r'File "[^"]*(/wavebed/[^"]*|/bin/wavebed)"')  # the package, its script
EXEC_WINDOW_S = 0.1  # s from exec at least: the interpreter starting, no code of wavebed yet
KILL_SLACK_TICKS = {"virtual": 1500, "realtime": 3000}  # see _kept_at_least
SAYS_NO_TICK = re.compile(r"tick|nothing|no result|before", re.IGNORECASE)


@dataclass
class Evidence:
    """What a case's run left: exit codes, outputs, when the signal went, the process tree."""

    case: Any  # tests.split.campaign.Case
    out: Path
    codes: dict[str, int | None]
    outputs: dict[str, tuple[str, str]]  # name: (stdout, stderr)
    sent: dict[str, Any]
    began_wall: float
    wall_s: float
    hung: bool
    lingered: list[str]
    left: list[str]
    killed: list[str]
    reference: Any = None  # q of the uninterrupted virtual run
    gone_wall: dict[str, float] = field(default_factory=dict)  # node: last seen alive
    phases: list[tuple[float, str, str]] = field(default_factory=list)  # (wall s, role, phase)


def judge(ev: Evidence) -> dict[str, Any]:
    """``outcome`` (one class for the table), ``problems`` (empty: the case holds), facts."""
    folder = Folder.read(ev.out)
    problems: list[str] = []
    problems += _processes(ev)
    problems += _tracebacks(ev, folder)
    result, more = _result(ev, folder)
    problems += more
    problems += _exit_codes(ev, folder)
    problems += truth.bits(ev, folder) + truth.stall_seen(ev, folder)
    problems += truth.stray_files(ev, folder) + truth.slow_stop(ev)
    if _at_exec(ev, folder) and not _processes(ev):
        result, problems = "killed at exec", []  # before any code of wavebed could run
    outcome = problems[0].split(":")[0] if problems else result
    return {
        "outcome": outcome,
        "ok": not problems,
        "problems": problems,
        "phase": truth.phase(ev, folder),
        "result": result,
        "facts": truth.facts(ev, folder),
    }


def _at_exec(ev: Evidence, folder: Folder) -> bool:
    """The signal came while the interpreter itself started, before a line of wavebed
    ran: Python's own KeyboardInterrupt (a traceback with no frame of wavebed), or
    the default action of a signal no code had a handler for yet, within the time
    an interpreter takes to start on this machine now; and nothing was written."""
    sent, case = ev.sent, ev.case
    if not sent.get("sent") or case.signal not in ("SIGINT", "SIGTERM") or case.layout == "node":
        return False
    if folder.summary is not None or any(s.report for s in folder.sides.values()):
        return False
    name = "command" if case.layout in ("run", "sim") else case.target
    said = "".join(ev.outputs[name])
    if TRACEBACK in said:  # site's own start-up (.pth files) has no frame of ours
        return not OUR_FRAME.search(said[said.find(TRACEBACK) :])
    silent = not said.strip() and ev.codes.get(name) == -signal.Signals[case.signal]
    return silent and sent["after_s"] <= interpreter_start_s()


def interpreter_start_s() -> float:
    """How long this machine takes now to start the interpreter (``python -c pass``),
    measured once per process, with a margin: the window no handler can cover."""
    global _START_S
    if _START_S is None:
        took = []
        for _ in range(3):
            began = time.monotonic()
            subprocess.run([sys.executable, "-c", "pass"], check=False)
            took.append(time.monotonic() - began)
        _START_S = max(EXEC_WINDOW_S, 1.5 * max(took))
    return _START_S


_START_S: float | None = None


def _processes(ev: Evidence) -> list[str]:
    found = []
    if ev.hung:
        found.append(f"hang: still running {ev.wall_s:.0f} s after its start (killed)")
    if ev.left:
        found.append(f"process left: {', '.join(ev.left)} alive after its command ended")
    elif ev.lingered:
        found.append(f"process left: {', '.join(ev.lingered)} outlived its command (< 5 s)")
    return found


def _tracebacks(ev: Evidence, folder: Folder) -> list[str]:
    texts = {
        f"{n} {s}": t
        for n, o in ev.outputs.items()
        for s, t in zip(("stdout", "stderr"), o, strict=True)
    }
    texts |= folder.logs
    return [f"traceback: in {where}: {last}" for where, last in tracebacks(texts).items()]


def _killed_side(ev: Evidence) -> str | None:
    case = ev.case
    if case.signal == "SIGKILL" and ev.sent.get("sent") and case.target in SIDES:
        return case.target
    return None


def _result(ev: Evidence, folder: Folder) -> tuple[str, list[str]]:
    """What result the case left (a class) and what is wrong with it."""
    if ev.case.layout == "sim":
        return _sim_result(ev, folder)
    return _split_result(ev, folder)


def _total(ev: Evidence) -> int:
    return truth.total_ticks(ev)


def _sim_result(ev: Evidence, folder: Folder) -> tuple[str, list[str]]:
    total, problems = _total(ev), []
    s = folder.summary
    if s is None or "_unreadable" in s:
        if folder.journal_rows > 0:
            return "lost run", [
                f"lost run: {folder.journal_rows} ticks in signals.chunks/, no summary"
            ]
        return _no_tick(ev, ev.outputs["command"][1])
    problems += _summary_ticks(folder, total)
    return _summary_class(folder, total), problems


def _no_tick(ev: Evidence, stderr: str) -> tuple[str, list[str]]:
    """No result and no tick ran: one line must say so (unless nothing was signalled,
    or the signal was SIGKILL or SIGSTOP: then the others' own reasons are what counts)."""
    said = lines(stderr)
    if not ev.sent.get("sent"):
        return "no result", ["no result: the session ended by itself with no result"]
    if ev.case.signal in ("SIGKILL", "SIGSTOP"):
        return "no tick", []
    if not said:
        return "no tick", ["no reason: interrupted before the first tick, nothing said why"]
    if len(said) > 2 and ev.case.layout != "node":  # the launcher adds a failed node's lines
        return "no tick", [f"noisy: {len(said)} lines before the first tick: {said[-1][:120]}"]
    if not SAYS_NO_TICK.search(said[-1]):
        return "no tick", [f"no reason: before the first tick it said only {said[-1][:120]!r}"]
    return "no tick", []


def _summary_class(folder: Folder, total: int) -> str:
    if folder.steps == total and folder.ended_by in ("finished", "diverged"):
        return "complete"
    if (folder.summary or {}).get("merge", {}).get("checkpoints"):
        return "checkpoints"
    return {"peer lost": "peer lost", "error": "error"}.get(folder.ended_by or "", "partial")


def _summary_ticks(folder: Folder, total: int) -> list[str]:
    """The summary's ticks against its signals and its own ``ended_by``."""
    found = []
    rows = -1 if folder.q is None else len(folder.q)
    if rows != folder.steps:
        found.append(f"ticks lost: summary says {folder.steps} ticks, signals.npz holds {rows}")
    if folder.steps > total or (folder.steps < total and folder.ended_by == "finished"):
        found.append(f"false result: ended_by finished with {folder.steps} of {total} ticks")
    if folder.journal_rows:
        found.append(f"stale file: signals.chunks/ ({folder.journal_rows} rows) beside the result")
    return found


def _split_result(ev: Evidence, folder: Folder) -> tuple[str, list[str]]:
    robot, controller = (folder.sides[r] for r in SIDES)
    killed = _killed_side(ev)
    problems = _side_ticks(ev, folder, killed)
    ran = max(robot.ticks, controller.ticks)
    parts = robot.has_part and controller.has_part
    if parts:
        problems += _merge_reads(folder)
    if folder.summary is not None and "_unreadable" not in folder.summary:
        problems += _summary_ticks(folder, _total(ev))
        saved = min(robot.rows, controller.rows)
        if folder.steps != saved:
            problems.append(
                f"ticks lost: the summary has {folder.steps} ticks, both sides saved {saved}"
            )
        return _summary_class(folder, _total(ev)), problems
    if folder.summary is not None:
        return "lost run", [*problems, f"lost run: summary.json unreadable ({folder.summary})"]
    merger_killed = ev.case.signal == "SIGKILL" and ev.sent.get("sent")
    if (
        parts
        and ev.case.layout == "two"
        and (merger_killed or not (robot.final and controller.final))
    ):
        return "merge by hand", problems  # no node could merge: `wavebed merge` reads the parts
    if parts:
        return "lost run", [*problems, f"lost run: both sides' parts ({ran} ticks) and no summary"]
    if killed is not None and not folder.sides[killed].has_part:
        if _kept_at_least(ev, folder, killed) == 0:
            return "killed before a checkpoint", problems
        return "lost run", [
            *problems,
            f"lost run: {killed} killed after {ran} ticks of the other side, no checkpoint",
        ]
    lost = [r for r in SIDES if not folder.sides[r].has_part]
    ran_alone = _held_before_epoch(ev, folder) or _stopped_before_its_first_tick(ev, folder)
    if (ran > 0 or robot.rows > 0 or controller.rows > 0) and not ran_alone:
        return "lost run", [*problems, f"lost run: {ran} ticks ran, no part of {', '.join(lost)}"]
    said_by = "command" if ev.case.layout in ("run", "node") else ev.case.target
    return _no_tick(ev, ev.outputs[said_by][1])


def _held_before_epoch(ev: Evidence, folder: Folder) -> bool:
    """Real time: the signalled side was stopped before the tick loops began (the other
    side's first tick), so it ran none and has no part; the other's ticks alone are no run."""
    case, sent = ev.case, ev.sent
    if case.mode != "realtime" or case.target not in SIDES or not sent.get("sent"):
        return False
    other = folder.sides["controller" if case.target == "robot" else "robot"].loop()
    return other is not None and sent["wall"] < other[0] + 0.01


def _stopped_before_its_first_tick(ev: Evidence, folder: Folder) -> bool:
    """Virtual time: the signalled side said it ran no tick and left no part; the other
    side's ticks were its lookahead alone (it may run ahead by the smallest delay on
    the zeros of t < 0, docs/guide/equations.md "Transmission (5), (21), (25)"), no run of the
    session."""
    case = ev.case
    if case.mode != "virtual" or case.target not in SIDES or case.layout != "two":
        return False
    said = lines(ev.outputs[case.target][1])
    return not folder.sides[case.target].has_part and any(
        "before the first tick" in line for line in said
    )


def _side_ticks(ev: Evidence, folder: Folder, killed: str | None) -> list[str]:
    """Each side: its final report's ticks all saved; a killed side's, to its last checkpoint."""
    found = []
    for role, side in folder.sides.items():
        if side.report is None:
            continue
        if "_unreadable" in side.report:
            found.append(f"ticks lost: {role}.json unreadable ({side.report['_unreadable']})")
        # in virtual time a side may have run ahead of the session's last tick (its
        # lookahead): it keeps those rows, the merge cuts them (summary's ticks: checked)
        elif side.final and not (side.saved == side.rows >= side.ticks):
            found.append(
                f"ticks lost: {role} ran {side.ticks} ticks, its report saved {side.saved}, "
                f"its chunks hold {side.rows}"
            )
        elif not side.final and role != killed:
            found.append(f"ticks lost: {role}.json is a checkpoint, its last word is missing")
        elif not side.final and side.rows < max(side.saved, _kept_at_least(ev, folder, role)):
            other = folder.sides["controller" if role == "robot" else "robot"]
            found.append(
                f"ticks lost: {role} killed, its chunks hold {side.rows} ticks "
                f"(report {side.saved}), the other side ran {other.ticks}"
            )
    return found


def _kept_at_least(ev: Evidence, folder: Folder, killed: str) -> int:
    """The ticks a side killed with SIGKILL must have left in its chunks: every whole
    checkpoint before the tick it was killed at, which is at least the other side's
    last tick less what that one may run on alone (virtual time: up to a delay; real
    time: until it sees the peer lost) and what the writer may still have held."""
    other = folder.sides["controller" if killed == "robot" else "robot"]
    slack = KILL_SLACK_TICKS[ev.case.mode]
    return CHECKPOINT * (max(0, other.ticks - slack) // CHECKPOINT)


def _merge_reads(folder: Folder) -> list[str]:
    """``wavebed merge OUT --out FRESH`` reads the parts (and gives the same bits)."""
    done = merge_again(folder.out)
    if done["code"] != 0:
        why = done.get("raised") or done["stderr"]
        return [f"merge fails: wavebed merge exit {done['code']}: {why}"]
    if folder.q is not None and done["q"] is not None and folder.q.tobytes() != done["q"].tobytes():
        return ["false result: wavebed merge of the parts differs from signals.npz"]
    return []


def _exit_codes(ev: Evidence, folder: Folder) -> list[str]:
    from tests.split.campaign_codes import exit_code_problems

    return exit_code_problems(ev, folder, child_codes(ev.outputs.get("command", ("", ""))[1]))
