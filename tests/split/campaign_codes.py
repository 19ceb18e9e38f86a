"""The exit codes an interrupted case must end with (docs/guide/exit-codes.md).

0 a complete run, 1 an error or a lost peer, 2 bad input, 130 interrupted (Ctrl-C,
SIGTERM); a process killed with SIGKILL shows -9. Beyond the command's own code,
every node whose report says how it ended must exit with that ending's code.
"""

from __future__ import annotations

from typing import Any

from tests.split.campaign_facts import SIDES, Folder

EXIT_OF = {"finished": 0, "diverged": 0, "peer lost": 1, "error": 1, "interrupted": 130}
ROLES = ("netem", *SIDES)


def exit_code_problems(ev: Any, folder: Folder, launcher_said: dict[str, int | None]) -> list[str]:
    """Every exit code of the case that is not the documented one (ev: campaign Evidence)."""
    if ev.hung:
        return []  # the harness killed it: its code says nothing
    complete = _complete(ev, folder)
    if ev.case.layout in ("run", "sim"):
        return _command(ev, folder, complete)
    if ev.case.layout == "node":
        found = _launcher_of_node(ev, folder, complete)
        return found + _nodes(ev, folder, launcher_said)
    return _nodes(ev, folder, ev.codes)


def _complete(ev: Any, folder: Folder) -> bool:
    s = folder.summary or {}
    return s.get("ended_by") in ("finished", "diverged") and folder.steps == round(
        ev.case.t_end / 0.001
    )


def _allowed(ev: Any, folder: Folder, complete: bool) -> set[int]:
    """The command's documented codes given the case's signal and its result."""
    sig, sent = ev.case.signal, ev.sent.get("sent")
    if not sent:
        return {0} if complete else {1}
    if ev.case.layout in ("run", "sim") or sig in ("SIGINT", "SIGTERM"):
        return {130, 0} if complete else {130}  # a node another process stops: the run too
    if sig == "SIGKILL":
        return {1}  # a node killed: the launcher ends the run as an error
    ended = folder.ended_by  # SIGSTOP: the run went on, or a peer was lost meanwhile
    return {0} if complete else ({1} if ended in ("peer lost", "error", None) else {0, 1})


def _command(ev: Any, folder: Folder, complete: bool) -> list[str]:
    code, allowed = ev.codes["command"], _allowed(ev, folder, complete)
    if code in allowed:
        return []
    return [_wrong(f"wavebed {ev.case.layout}", code, allowed, folder)]


def _launcher_of_node(ev: Any, folder: Folder, complete: bool) -> list[str]:
    code, allowed = ev.codes["command"], _allowed(ev, folder, complete)
    if code in allowed:
        return []
    return [
        _wrong(f"wavebed run ({ev.case.signal} to its {ev.case.target})", code, allowed, folder)
    ]


def _nodes(ev: Any, folder: Folder, codes: dict[str, int | None]) -> list[str]:
    """Each node's code: the signalled one's as its signal says, every one's as its report."""
    found = []
    for role in ROLES:
        if role not in codes:
            continue
        code = codes[role]
        target = ev.sent.get("sent") and role == ev.case.target
        if target and ev.case.signal == "SIGKILL":
            if code != -9:
                found.append(f"exit code: {role} killed with SIGKILL exited {code}")
            continue
        if code is not None and code < 0:
            found.append(f"exit code: {role} ended by signal {-code} (exit {code}), not by itself")
            continue
        report = folder.netem if role == "netem" else (folder.sides[role].report or None)
        final = role == "netem" or (report or {}).get("final") is True
        ended = (report or {}).get("ended_by") if final else None
        if ended in EXIT_OF and code != EXIT_OF[ended]:
            found.append(f"exit code: {role} exited {code}, its report says {ended!r}")
        elif target and ev.case.signal in ("SIGINT", "SIGTERM") and code not in (130, 0):
            found.append(f"exit code: {role} got {ev.case.signal} and exited {code}, not 130")
        elif code not in (0, 1, 130, None):
            found.append(f"exit code: {role} exited {code}")
    return found


def _wrong(who: str, code: int | None, allowed: set[int], folder: Folder) -> str:
    ended = folder.ended_by or "no result"
    want = " or ".join(str(c) for c in sorted(allowed))
    return f"exit code: {who} exited {code}, documented {want} ({ended}, {folder.steps} ticks)"
