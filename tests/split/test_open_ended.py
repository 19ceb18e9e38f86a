"""t_end = inf: a real-time run goes on until it is stopped, in bounded memory
(docs/ARCHITECTURE.md "The three modes"); sim and virtual time refuse it in one
line."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tests.split.helpers import ROOT, load_signals, run_cli
from wavebed.core.chunks import Journal

FIG9 = str(ROOT / "scenarios" / "paper_fig9.toml")


@pytest.mark.parametrize("command", [["sim"], ["run"], ["run", "--mode", "virtual"]])
def test_an_open_ended_run_outside_real_time_is_refused_in_one_line(command, tmp_path):
    done = run_cli(*command, FIG9, "--set", "t_end=inf", "--out", str(tmp_path / "out"))
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.strip().splitlines() == [
        "wavebed: error: t_end: inf (until stopped) runs only in real time "
        "(wavebed run --mode realtime, stopped with Ctrl-C); give sim and virtual time "
        "a number of seconds"
    ]
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_an_open_ended_real_time_run_stopped_by_ctrl_c_keeps_every_tick_it_ran(tmp_path):
    """Ctrl-C after 11 s: three chunks a side on disk, two or so in memory; the merged
    result holds every tick both sides ran and says the run had no end."""
    out = tmp_path / "forever"
    args = [sys.executable, "-m", "wavebed", "run", FIG9, "--mode", "realtime"]
    args += ["--set", "t_end=inf", "--out", str(out), "--rerun", "off"]
    launcher = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    robot = Journal(out / "robot.chunks")
    deadline = time.monotonic() + 90
    while robot.rows() < 10_000 and time.monotonic() < deadline:  # two chunks: past 10 s
        assert launcher.poll() is None, launcher.communicate()
        time.sleep(0.2)
    launcher.send_signal(signal.SIGINT)
    stdout, stderr = launcher.communicate(timeout=60)
    assert launcher.returncode == 130, stdout.decode() + stderr.decode()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["t_end_requested"] == "inf" and summary["ended_by"] == "interrupted"
    assert "(t_end = inf: until stopped)" in stdout.decode().splitlines()[0]
    steps = summary["steps"]
    assert steps >= 10_000 and len(load_signals(out)["q"]) == steps
    for role in ("robot", "controller"):
        report = summary["split"][role]
        assert report["ticks_saved"] >= steps and report["rows_in_memory"] <= 10_000, report
        assert Journal(out / f"{role}.chunks").paths()[1][0] == 5000  # 5 s of ticks a chunk
    assert np.isfinite(load_signals(out)["q"]).all()
