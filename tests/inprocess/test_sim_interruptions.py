"""``wavebed sim`` stopped by a real SIGINT or SIGTERM at each moment of its run.

Each test starts ``wavebed sim`` as a process with $WAVEBED_PHASE_LOG
(wavebed/cli/sim.py: ``sim start``, ``sim loaded``, ``sim loop``, ``sim
saving``, ``sim saved``) and sends the signal when the phase it aims at is
reached: before the first tick nothing is written (one line), in the loop the
ticks so far are a complete result, during the final save the signal waits
until the result is whole. No temporary file is ever left.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
STOPS = [signal.SIGINT, signal.SIGTERM]


class Sim:
    """A ``wavebed sim`` process and its phase log."""

    def __init__(self, tmp_path: Path, *args: str):
        self.log, self.out = tmp_path / "phases.log", tmp_path / "out"
        env = {**os.environ, "WAVEBED_PHASE_LOG": str(self.log)}
        cmd = [sys.executable, "-m", "wavebed.cli", "sim", *args, "--out", str(self.out)]
        self.proc = subprocess.Popen(
            cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )

    def phases(self, column: int = 0) -> dict[str, float]:
        """Phase → wall time it was reached (s since the epoch; ``column`` 1: the
        process's CPU time then, s)."""
        if not self.log.is_file():
            return {}
        lines = [line.split() for line in self.log.read_text().splitlines()]
        return {f"{p[2]} {p[3]}": float(p[column]) for p in lines if len(p) == 4}

    def cpu(self) -> float:
        """The process's CPU time so far (user + system, s), as mark_phase reads it."""
        stat = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(stat[11]) + int(stat[12])) / os.sysconf("SC_CLK_TCK")

    def wait_for(self, phase: str, timeout: float = 120.0) -> float:
        """Wait until ``phase`` is logged; its time."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            at = self.phases().get(phase)
            if at is not None:
                return at
            if self.proc.poll() is not None:
                raise AssertionError(f"ended before {phase!r}: {self.proc.communicate()}")
            time.sleep(0.005)
        raise AssertionError(f"no {phase!r} within {timeout} s")

    def signal(self, signum: int) -> float:
        """Send ``signum``; the wall time it was sent."""
        sent = time.time()
        self.proc.send_signal(signum)
        return sent

    def end(self, timeout: float = 120.0) -> tuple[int, str, str]:
        out, err = self.proc.communicate(timeout=timeout)
        return self.proc.returncode, out, err

    def summary(self) -> dict:
        return json.loads((self.out / "summary.json").read_text())

    def rows(self) -> int:
        with np.load(self.out / "signals.npz") as data:
            return len(data["t"])


def no_temporary_files(folder: Path) -> list[str]:
    return [str(p) for p in folder.rglob("*") if p.name.endswith(".tmp")] if folder.exists() else []


@pytest.mark.slow
@pytest.mark.parametrize("signum", STOPS, ids=lambda s: s.name)
def test_a_signal_during_the_final_save_waits_until_the_result_is_whole(tmp_path, signum):
    sim = Sim(tmp_path, "paper_fig9", "--set", "t_end=100")
    sim.wait_for("sim saving")
    sim.signal(signum)
    time.sleep(0.1)
    sim.signal(signal.SIGINT)  # a second Ctrl-C during the save loses nothing either
    code, _, err = sim.end()
    assert code == 130, err
    summary = sim.summary()
    assert summary["ended_by"] == "finished"  # every tick ran: the summary says so
    assert summary["steps"] == sim.rows() == 100_000
    assert (sim.out / "figure.png").is_file()
    assert not (sim.out / "signals.chunks").exists()
    assert no_temporary_files(sim.out) == []
    assert "Traceback" not in err and "the result is being written" in err


@pytest.mark.slow
@pytest.mark.parametrize("signum", STOPS, ids=lambda s: s.name)
def test_a_signal_in_the_loop_writes_the_ticks_so_far_as_a_complete_result(tmp_path, signum):
    sim = Sim(tmp_path, "paper_fig9", "--set", "t_end=500", "--no-figure")
    sim.wait_for("sim loop")
    time.sleep(0.5)
    sim.signal(signum)
    code, out, err = sim.end()
    assert code == 130, err
    summary = sim.summary()
    assert summary["ended_by"] == "interrupted"
    assert 0 < summary["steps"] == sim.rows() < 500_000
    assert "interrupted at t =" in out
    assert no_temporary_files(sim.out) == [] and "Traceback" not in err


@pytest.mark.slow
@pytest.mark.parametrize("signum", STOPS, ids=lambda s: s.name)
def test_a_signal_before_the_first_tick_says_in_one_line_that_nothing_ran(tmp_path, signum):
    sim = Sim(tmp_path, "paper_fig9", "--set", "t_end=500")
    sim.wait_for("sim start")  # loading, the model and the checks follow
    sim.signal(signum)
    code, out, err = sim.end()
    assert code == 130
    assert "sim loop" not in sim.phases()
    assert err.strip() == "wavebed: interrupted before the first tick: nothing was run or written"
    assert out == "" and not sim.out.exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("engine", "signum"),
    [("compiled", signal.SIGINT), ("compiled", signal.SIGTERM), ("python", signal.SIGINT)],
)
def test_a_signal_is_honoured_within_a_second_however_costly_a_tick(tmp_path, engine, signum):
    # 10000 substeps: a tick costs ~70 ms compiled, ~0.25 s in Python (measured); one
    # kernel call of 1000 ticks took 70 s of CPU before its calls were sized by wall time
    args = ("paper_fig9", "--set", "t_end=60", "--set", "robot.substeps=10000")
    sim = Sim(tmp_path, *args, "--engine", engine, "--no-figure")
    sim.wait_for("sim loop")
    time.sleep(0.3)
    cpu = sim.cpu()
    sim.signal(signum)
    sim.wait_for("sim saving", timeout=120)
    code, _, err = sim.end()
    assert code == 130, err
    # the work done after the signal (CPU s: on a quiet machine the same in wall time;
    # a busy one stretches wall time, not this): at most one short kernel call or tick
    assert sim.phases(column=1)["sim saving"] - cpu < 1.0
    assert sim.summary()["ended_by"] == "interrupted" and sim.summary()["steps"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("phase", ["sim start", "sim saving"])
def test_a_burst_of_signals_ends_with_the_documented_code_and_no_traceback(tmp_path, phase):
    # a signal every 20 ms from the phase on, through the save and the exit itself
    sim = Sim(tmp_path, "paper_fig9", "--set", "t_end=20", "--no-figure")
    sim.wait_for(phase)
    while sim.proc.poll() is None:
        sim.signal(signal.SIGINT)
        time.sleep(0.02)
    code, _, err = sim.end()
    assert code == 130, err
    assert "Traceback" not in err
    if phase == "sim saving":
        assert sim.summary()["ended_by"] == "finished" and sim.rows() == 20_000
    else:
        assert not sim.out.exists()
