"""One folder, one session: what an ``--out`` holds, and ``--force``
(docs/ARCHITECTURE.md "Ending and results").

A node, ``wavebed run``, ``wavebed sim`` and ``wavebed merge`` refuse an
``--out`` that already holds result files (:data:`RESULT_FILES`) of another
session, exit 2, saying what they are (a ``wavebed sim`` or split result of
which time, scenario and status, or a session's unmerged parts:
:func:`describe`), unless ``--force``, which deletes every file of the old
result first (its result files, and its nodes' logs and Rerun recordings,
:data:`OLD_RESULT_EXTRAS`). So a merge can never mix halves of two sessions,
and no old ``figure.png`` or node file stays beside a new summary. Nothing is
deleted without ``--force``.

**A folder per run** (without ``--out``, :mod:`wavebed.split.results.run_folders`):
each run gets a new folder under ``results/<scenario>/``, and
``results/<scenario>/latest`` links to the newest complete one.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from wavebed.split.results.merge_lock import LOCK
from wavebed.split.results.parts import read_json

# every result file, and the file that names its session
SESSION_NAMED_BY = {
    "robot.chunks": "robot.json",
    "robot.json": "robot.json",
    "controller.chunks": "controller.json",
    "controller.json": "controller.json",
    "netem.json": "netem.json",
    "netem.chunks": "netem.json",
    "summary.json": "summary.json",
    "signals.npz": "summary.json",
    "figure.png": "summary.json",
    LOCK: LOCK,
}
RESULT_FILES = tuple(SESSION_NAMED_BY)
# what else an old result holds: the launcher's logs, the Rerun recordings (--force deletes them)
OLD_RESULT_EXTRAS = (
    *(f"{name}.{ext}" for name in ("robot", "controller", "netem") for ext in ("log", "rrd")),
    "run.rrd",
)


class OutInUse(ValueError):
    """``--out`` holds another session's results (bad input: exit 2)."""


def session_of(folder: Path, name: str) -> str | None:
    """The session a result file in ``folder`` belongs to (None: unknown). A merge's
    file without its summary.json is of the session the merge's :data:`LOCK` names
    (a merger killed before it wrote the summary)."""
    named_by = SESSION_NAMED_BY[name]
    session = read_json(folder / named_by).get("session")
    if session is None and named_by == "summary.json" and not (folder / named_by).exists():
        session = read_json(folder / LOCK).get("session")
    return session if isinstance(session, str) and session else None


def foreign_files(folder: Path, session: str | None = None) -> dict[str, str | None]:
    """Result files in ``folder`` not of ``session`` (None: of no session yet), with theirs."""
    found = {}
    for name in RESULT_FILES:
        if (folder / name).exists():
            theirs = session_of(folder, name)
            if session is None or theirs != session:
                found[name] = theirs
    return found


def claim_out(
    folder: Path, force: bool, session: str | None = None, keep: tuple[str, ...] = ()
) -> None:
    """Make ``folder`` fit for ``session``: refuse others' results, or delete them (``force``).

    A node calls it before it joins (its session has no files yet, so every
    result file there is another session's); ``wavebed merge`` with the
    session it merges. With ``force`` every file of the old result goes
    (:data:`OLD_RESULT_EXTRAS` too), so nothing of it stays mixed with the
    new one, but ``keep`` (a node keeps ``run.rrd``: Docker's Rerun collector is
    writing it as the nodes start; docker/run.sh replaces the old one). Raises
    :class:`OutInUse`, whose text says what the files are.
    """
    if folder.exists() and not folder.is_dir():
        raise OutInUse(f"--out {folder}: not a directory")
    found = foreign_files(folder, session) if folder.is_dir() else {}
    if not found:
        return
    if not force:
        raise OutInUse(
            f"--out {folder} holds {describe(folder, found)}: add --force to replace it, "
            "or choose another --out"
        )
    for name in (*found, *(n for n in OLD_RESULT_EXTRAS if n not in keep)):
        if (folder / name).is_dir():  # a side's or the proxy's chunks
            shutil.rmtree(folder / name, onerror=_gone_is_fine)
        else:
            (folder / name).unlink(missing_ok=True)


def describe(folder: Path, found: dict[str, str | None]) -> str:
    """What the result files ``found`` in ``folder`` are, for a refusal: ``a `wavebed
    sim` result of 2026-12-24 23:40 UTC (paper_fig9, converged)``, a split result of a
    session, a session's unmerged parts, or files of no known session."""
    if "summary.json" in found:
        summary = read_json(folder / "summary.json")
        if summary:
            return _described_summary(folder, summary)
    reports = [n for n in ("robot.json", "controller.json", "netem.json") if n in found]
    sessions = sorted({s for n in reports if (s := found[n]) is not None})
    if sessions:
        when = _written_at(*(folder / n for n in reports))
        roles = ", ".join(n.removesuffix(".json") for n in reports)
        return f"the unmerged parts of split session {', '.join(sessions)} of {when} ({roles})"
    names = list(found)
    shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
    return f"result files of no known session ({shown})"


def _described_summary(folder: Path, summary: dict[str, Any]) -> str:
    config = summary.get("config")
    name = config.get("name") if isinstance(config, dict) else None
    what = ", ".join(str(x) for x in (name, summary.get("status")) if x)
    when = _written_at(folder / "summary.json")
    if "split" in summary or summary.get("session"):
        session = summary.get("session") or "unknown"
        who = "`wavebed run`" if (folder / "netem.log").exists() else "split (nodes')"
        return f"a {who} result of {when} ({what}, session {session})"
    return f"a `wavebed sim` result of {when} ({what})"


def _written_at(*paths: Path) -> str:
    """When the newest of ``paths`` was written, in UTC to the minute."""
    import time

    stamps = [p.stat().st_mtime for p in paths if p.exists()]
    if not stamps:
        return "unknown time"
    return time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(max(stamps)))


def _gone_is_fine(function, path, exc_info) -> None:
    """rmtree's error handler: the three nodes of a session claim one ``--out`` with
    ``--force`` at once, so a file another one removed first is no error; others are."""
    if not isinstance(exc_info[1], FileNotFoundError):
        raise exc_info[1]
