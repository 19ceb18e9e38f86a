"""`wavebed run` start-up mechanisms (docs/decisions/0003-forked-nodes.md): phase marks, and the
nodes forked from the launcher after its imports, so they import no library again."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from tests.split.helpers import ROOT

FIG9 = ROOT / "scenarios" / "paper_fig9.toml"


@pytest.fixture(scope="module")
def traced_run(tmp_path_factory):
    """One short virtual run with phase marks and Python's import trace on."""
    out = tmp_path_factory.mktemp("startup")
    log = out / "phases.log"
    env = {**os.environ, "WAVEBED_PHASE_LOG": str(log), "PYTHONPROFILEIMPORTTIME": "1"}
    cmd = [sys.executable, "-m", "wavebed.cli", "run", str(FIG9), "--out", str(out / "run")]
    done = subprocess.run(
        [*cmd, "--quiet", "--no-figure", "--set", "t_end=1"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return out / "run", log


@pytest.mark.slow
def test_the_nodes_import_neither_numpy_nor_pinocchio_of_their_own(traced_run):
    # Python's import trace (one line per module imported, on stderr = the node's
    # log) shows what each forked node imported after the fork: the launcher had
    # numpy and the robot model loaded before it forked them.
    out, _ = traced_run
    traces = {r: (out / f"{r}.log").read_text() for r in ("robot", "controller", "netem")}
    assert all("import time:" in trace for trace in traces.values())  # the trace is on
    imported = {r: [m for m in (" numpy\n", " pinocchio\n") if m in t] for r, t in traces.items()}
    assert imported == {"robot": [], "controller": [], "netem": []}


def test_every_process_marks_its_phases_in_order(traced_run):
    _, log = traced_run
    marks: dict[str, list[str]] = {}
    last_wall: dict[str, float] = {}
    for line in log.read_text().splitlines():
        wall, cpu, role, phase = line.split()
        assert float(cpu) > 0 and float(wall) >= last_wall.get(role, 0.0)
        last_wall[role] = float(wall)
        marks.setdefault(role, []).append(phase)
    side = ["node", "model", "transport", "joined", "ran", "saved"]
    assert marks == {
        "run": ["start", "launched", "children_done", "merged"],
        "robot": side,
        "controller": side,
        "netem": ["node", "model", "transport", "joined", "saved"],
    }
