"""The truth of an interrupted case's result, where its signal landed, and what to keep of it.

A virtual-time result (and a real-time one that says it equals virtual time)
must have the bits of the uninterrupted ``wavebed sim`` to its last tick; a
real-time process held stopped inside the loops must show in the reports; a
SIGINT or SIGTERM must end its process within :data:`SLOW_STOP_S`, beside the
saving and merging it did after the signal (their times the processes marked in
$WAVEBED_PHASE_LOG: that work is held whole by design, and its length is the
machine's load, not a failure to honour the signal).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tests.split.campaign_facts import TMP_FILE, Folder, lines

CHECKPOINT = 5000  # ticks a side's checkpoint holds (wavebed.split.side.report, dt = 1 ms)
DT = 0.001
SLOW_STOP_S = 10.0  # a stop honoured later than this is a problem even on a busy machine
# (first, last) phase of the work a signal waits for (wavebed.split.session.console.mark_phase)
HELD_WORK = {"sim": ("saving", "saved"), "run": ("children_done", "merged")}
NODE_SAVE = ("ran", "saved")  # a node's checkpoint and final save, after its loop


def total_ticks(ev: Any) -> int:
    return round(ev.case.t_end / DT)


def bits(ev: Any, folder: Folder) -> list[str]:
    """Virtual time, or real time that says it equals it: the reference's bits, to the last tick."""
    if ev.reference is None or folder.q is None or folder.summary is None:
        return []
    claims = (folder.summary.get("realtime") or {}).get("equals_virtual_time")
    if ev.case.mode == "realtime" and not claims:
        return []
    n = len(folder.q)
    if folder.q.shape[1:] != ev.reference.shape[1:] or n > len(ev.reference):
        return [f"false result: q has shape {folder.q.shape}"]
    if folder.q.tobytes() != ev.reference[:n].tobytes():
        bad = int(np.argmax(np.any(folder.q != ev.reference[:n], axis=1)))
        said = "says it equals virtual time, but" if claims else "virtual time, but"
        return [f"false result: {said} q differs from wavebed sim's from tick {bad}"]
    return []


def stall_seen(ev: Any, folder: Folder) -> list[str]:
    """A real-time process held stopped inside both sides' loops shows in its report:
    a side's deadline misses, the proxy's samples forwarded after their due time."""
    case, sent = ev.case, ev.sent
    if case.mode != "realtime" or case.signal != "SIGSTOP" or "resumed_wall" not in sent:
        return []
    loops = [s.loop() for s in folder.sides.values()]
    if None in loops or folder.ended_by != "finished":
        return []
    inner = (max(lo[0] for lo in loops) + 0.05, min(lo[1] for lo in loops) - 0.05)  # type: ignore[index]
    if not inner[0] < sent["wall"] < sent["resumed_wall"] < inner[1]:
        return []
    held = sent["resumed_wall"] - sent["wall"]
    if case.target == "netem":
        directions = (folder.netem or {}).get("directions", {}).values()
        if sum(int(d.get("forwarded_after_due") or 0) for d in directions) == 0:
            return [
                f"false result: netem held {held:.1f} s, no sample forwarded after its due time"
            ]
        return []
    timing = (folder.sides[case.target].report or {}).get("timing") or {}
    if not timing.get("deadline_misses"):
        return [f"false result: {case.target} held {held:.1f} s in its loop, 0 deadline misses"]
    return []


def _tmp_owner(ev: Any, folder: Folder) -> list[bool]:
    """Per stray temporary file: True unless the process the case killed (SIGKILL) left it."""
    killed = ev.sent.get("pid") if ev.case.signal == "SIGKILL" and ev.sent.get("sent") else None
    owners = (TMP_FILE.match(Path(name).name) for name in folder.tmp_files)
    return [not (m and int(m.group(1)) == killed) for m in owners]


def phase(ev: Any, folder: Folder) -> str:
    """Where the signal landed: start-up, loop, checkpoint, save, merge (or after the end)."""
    if not ev.sent.get("sent"):
        return "after the end"
    at = ev.sent["wall"]
    if ev.case.layout == "sim":
        if folder.summary is None:
            return "start-up"
        return "save" if folder.steps == total_ticks(ev) else "loop"
    loops = [s.loop() for s in folder.sides.values() if s.loop() is not None and s.ticks]
    if not loops:
        return "loop" if any(s.ticks for s in folder.sides.values()) else "start-up"
    start, end = min(s for s, _ in loops), max(e for _, e in loops)
    if at < start:
        return "start-up"
    if at <= end:
        ticks = max(s.ticks for s in folder.sides.values())
        tick = (at - start) / max(end - start, 1e-9) * ticks
        return "checkpoint" if 0 < tick % CHECKPOINT < 250 and tick > 250 else "loop"
    roles = ("netem", "robot", "controller")
    nodes_gone = max((w for n, w in ev.gone_wall.items() if n in roles), default=None)
    if ev.case.layout in ("run", "node") and nodes_gone is not None and at > nodes_gone:
        return "merge"
    return "save"


def facts(ev: Any, folder: Folder) -> dict[str, Any]:
    """What the table's reader needs to see what happened, kept in the JSON."""
    return {
        "codes": ev.codes,
        "sent": {k: v for k, v in ev.sent.items() if k != "wall"},
        "wall_s": round(ev.wall_s, 2),
        "exit_after_signal_s": _exit_after_signal(ev),
        "stop_s": stop_s(ev),
        "saving_or_merging_s": _held_s(ev),
        "summary": None
        if folder.summary is None
        else {k: folder.summary.get(k) for k in ("ended_by", "steps", "merge", "realtime")},
        "sides": {
            r: {
                "final": s.final,
                "ticks": s.ticks,
                "saved": s.saved,
                "rows": s.rows,
                "ended_by": (s.report or {}).get("ended_by"),
            }
            for r, s in folder.sides.items()
        },
        "stderr_tail": {n: lines(o[1])[-3:] for n, o in ev.outputs.items() if o[1].strip()},
        "out": str(ev.out),
    }


def _exit_after_signal(ev: Any) -> float | None:
    if not ev.sent.get("sent"):
        return None
    return round(ev.began_wall + ev.wall_s - ev.sent["wall"], 2)


def stray_files(ev: Any, folder: Folder) -> list[str]:
    """Temporary files left (those of the process the case killed with SIGKILL excepted)."""
    stray = [n for n, p in zip(folder.tmp_files, _tmp_owner(ev, folder), strict=True) if p]
    return [f"stale file: {', '.join(stray[:3])}"] if stray else []


def slow_stop(ev: Any) -> list[str]:
    """A SIGINT or SIGTERM its target took longer than :data:`SLOW_STOP_S` to honour,
    the saving and merging its processes measured after the signal not counted."""
    took = stop_s(ev)
    if ev.case.signal not in ("SIGINT", "SIGTERM") or took is None:
        return []
    held = held_work_s(ev.phases, ev.sent["wall"], ev.sent["wall"] + took)
    if took - held > SLOW_STOP_S:
        return [
            f"slow stop: {ev.case.target} ended {took:.1f} s after its {ev.case.signal} "
            f"({held:.1f} s of it saving or merging)"
        ]
    return []


def _held_s(ev: Any) -> float | None:
    took = stop_s(ev)
    return (
        None
        if took is None
        else round(held_work_s(ev.phases, ev.sent["wall"], ev.sent["wall"] + took), 2)
    )


def held_work_s(marks: list[tuple[float, str, str]], sent: float, gone: float) -> float:
    """s of ``sent`` … ``gone`` that a process spent saving or merging (the union of
    the intervals its phase marks bound)."""
    began: dict[str, float] = {}
    spans = []
    for wall, role, phase in sorted(marks):
        first, last = HELD_WORK.get(role, NODE_SAVE)
        if phase == first:
            began[role] = wall
        elif phase == last and role in began:
            spans.append((max(began.pop(role), sent), min(wall, gone)))
    total, reach = 0.0, sent
    for a, b in sorted(s for s in spans if s[1] > s[0]):
        a = max(a, reach)
        if b > a:
            total, reach = total + b - a, b
    return total


def stop_s(ev: Any) -> float | None:
    """s from the signal to its target's exit (the command's, or the node's)."""
    if not ev.sent.get("sent"):
        return None
    gone = ev.gone_wall.get(ev.case.target)  # seen every 20 ms: that is its precision
    return None if gone is None else round(max(0.0, gone - ev.sent["wall"]), 2)
