"""What an interrupted case left on disk, read without trusting it (tests/split/campaign.py).

Every reader returns what it found and never raises on a missing, partial or
malformed file: the campaign judges those, it must not crash on them.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

SIDES = ("robot", "controller")
TRACEBACK = "Traceback (most recent call last)"
# the launcher's "(netem exit 130, robot exit 0, controller exit -9)"
CHILD_CODE = re.compile(r"\b(netem|robot|controller) exit (-?\d+|None)\b")
TMP_FILE = re.compile(r"^\..+\.(\d+)\.[0-9a-f]+\.tmp$")  # wavebed.core.files.atomic_write


def read_phases(path: Path) -> list[tuple[float, str, str]]:
    """The phases the case's processes marked ($WAVEBED_PHASE_LOG): (wall s, role, phase)."""
    marks = []
    with contextlib.suppress(OSError):
        for line in path.read_text().splitlines():
            parts = line.split()
            with contextlib.suppress(ValueError, IndexError):
                marks.append((float(parts[0]), parts[2], parts[3]))
    return marks


def read_json(path: Path) -> dict[str, Any] | None:
    """The JSON object at ``path``; None if missing, {} with ``_unreadable`` if malformed."""
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        return {"_unreadable": str(err)}
    return data if isinstance(data, dict) else {"_unreadable": "not an object"}


def signals_q(path: Path) -> np.ndarray | None:
    """``q`` of a signals.npz; None if missing or unreadable."""
    try:
        with np.load(path) as data:
            return np.asarray(data["q"])
    except (OSError, ValueError, KeyError):
        return None


def chunk_rows(folder: Path) -> int:
    """Rows in the complete chunks of a side's (or the sim's) journal."""
    from wavebed.core.chunks import Journal

    try:
        return Journal(folder).rows()
    except (OSError, ValueError, KeyError):
        return -1


@dataclass
class Side:
    """One side's part: its report (None: none) and the rows its chunks hold."""

    role: str
    report: dict[str, Any] | None
    rows: int

    @property
    def has_part(self) -> bool:
        """What a merge takes: a readable report and at least one chunk."""
        return bool(self.report) and "_unreadable" not in self.report and self.rows > 0

    @property
    def final(self) -> bool:
        return bool(self.report) and self.report.get("final") is True

    @property
    def ticks(self) -> int:
        return int((self.report or {}).get("ticks") or 0)

    @property
    def saved(self) -> int:
        return int((self.report or {}).get("ticks_saved") or 0)

    def loop(self) -> tuple[float, float] | None:
        """Wall-clock (start, end) of its tick loop, from its final report."""
        r = self.report or {}
        if not isinstance(r.get("ended_at"), (int, float)):
            return None
        if r.get("mode") == "realtime":  # wall_time_s holds the wait for the epoch too
            dt = float((r.get("scenario") or {}).get("dt") or 0.001)
            return r["ended_at"] - int(r.get("ticks") or 0) * dt, r["ended_at"]
        return r["ended_at"] - float(r.get("wall_time_s") or 0.0), r["ended_at"]


@dataclass
class Folder:
    """A case's ``--out`` after the case: result, parts, logs, stray files."""

    out: Path
    summary: dict[str, Any] | None = None
    q: np.ndarray | None = None
    sides: dict[str, Side] = field(default_factory=dict)
    netem: dict[str, Any] | None = None
    logs: dict[str, str] = field(default_factory=dict)
    tmp_files: list[str] = field(default_factory=list)
    journal_rows: int = 0  # rows left in signals.chunks/ (sim's or the merge's journal)

    @classmethod
    def read(cls, out: Path) -> Folder:
        f = cls(out, sides={role: Side(role, None, 0) for role in SIDES})
        if not out.is_dir():
            return f
        f.summary = read_json(out / "summary.json")
        f.q = signals_q(out / "signals.npz")
        for role in SIDES:
            f.sides[role] = Side(
                role, read_json(out / f"{role}.json"), chunk_rows(out / f"{role}.chunks")
            )
        f.netem = read_json(out / "netem.json")
        for log in out.glob("*.log"):
            with contextlib.suppress(OSError):
                f.logs[log.name] = log.read_text(errors="replace")
        f.tmp_files = sorted(str(p.relative_to(out)) for p in out.rglob("*.tmp"))
        if (out / "signals.chunks").is_dir():
            f.journal_rows = chunk_rows(out / "signals.chunks")
        return f

    @property
    def steps(self) -> int:
        return int((self.summary or {}).get("steps") or 0)

    @property
    def ended_by(self) -> str | None:
        return None if not self.summary else self.summary.get("ended_by")

    def tmp_pids(self) -> set[int]:
        """The pids that wrote the stray temporary files."""
        found = (TMP_FILE.match(Path(name).name) for name in self.tmp_files)
        return {int(m.group(1)) for m in found if m}


def tracebacks(texts: dict[str, str]) -> dict[str, str]:
    """Where a Python traceback was printed, with its last line (the exception)."""
    found = {}
    for where, text in texts.items():
        if TRACEBACK in text:
            tail = text[text.rfind(TRACEBACK) :].strip().splitlines()
            found[where] = tail[-1][:200] if tail else ""
    return found


def child_codes(stderr: str) -> dict[str, int | None]:
    """The children's exit codes the launcher printed (the last mention of each)."""
    codes: dict[str, int | None] = {}
    for role, code in CHILD_CODE.findall(stderr):
        codes[role] = None if code == "None" else int(code)
    return codes


def lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


def merge_again(out: Path) -> dict[str, Any]:
    """``wavebed merge OUT --out FRESH``, in this process: its exit code, stderr, ``q``."""
    from wavebed.cli.commands import main

    with tempfile.TemporaryDirectory(prefix="campaign-merge-") as fresh:
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = main(["merge", str(out), "--out", fresh, "--no-figure", "--quiet"])
        except (Exception, SystemExit) as exc:  # what the command let escape: a traceback
            return {"code": None, "stderr": err.getvalue(), "raised": repr(exc)[:300]}
        q = signals_q(Path(fresh) / "signals.npz")
        return {"code": code, "stderr": err.getvalue().strip()[-300:], "q": q}
