"""The live log runs in a logger process off the control loop (docs/ARCHITECTURE.md "Rerun");
``--rerun-every``.

- A split run's recording, made by the three nodes' logger processes, holds
  every entity of the in-process recording of the same run with the same rows.
- A logger that falls behind never blocks the loop: a real logger process,
  stopped with SIGSTOP (it takes nothing from its pipe), while a side's
  recorder is fed 20 s of rows; each poll stays short, the windows that do not
  fit are dropped and counted, and after SIGCONT everything else arrives.
- The logger process runs SCHED_OTHER at nice 19 whatever its parent runs.
- ``--rerun-every N`` keeps the ticks divisible by N in every plot.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tests.recording.rrd_helpers import read_rrd
from tests.split.helpers import ROOT, run_cli
from wavebed.cli import commands as cli
from wavebed.core.scenario_load import load_scenario
from wavebed.core.signals import SignalLog
from wavebed.inprocess import simulate
from wavebed.recording import live
from wavebed.recording.live import WINDOW
from wavebed.recording.side_recorder import SideRecorder

FIG9 = ROOT / "scenarios" / "paper_fig9.toml"
BLOCKED_S = 120  # the 20 000 polls take ~1 s; this long means one blocked
# counted by the split processes only: the sides' packets, the proxy's late forwards
LIVE_ONLY = ("/robot/packets/", "/controller/packets/", "/netem/T1/packets/forwarded_after_due")
LIVE_ONLY += ("/netem/T2/packets/forwarded_after_due",)


def _saved(tmp_path, command: str, t_end: float, *extra: str):
    out = tmp_path / command
    args = [command, str(FIG9), "--out", str(out), "--quiet", "--no-figure", "--rerun", "save"]
    done = run_cli(*args, "--set", f"t_end={t_end}", *extra)
    assert done.returncode == 0, done.stdout + done.stderr
    return read_rrd(out / "run.rrd")


@pytest.mark.slow
def test_split_run_logged_off_the_loop_has_every_entity_and_row_of_the_in_process_run(tmp_path):
    split = _saved(tmp_path, "run", 1.0)
    inproc = _saved(tmp_path, "sim", 1.0)
    assert set(inproc.rows) <= set(split.rows)
    extra = {e for e in set(split.rows) - set(inproc.rows) if not e.startswith(LIVE_ONLY)}
    assert extra == set()
    for entity, rows in inproc.rows.items():
        if "/packets/" in entity:  # counters: after every window (live) or every 100 sends
            continue
        assert split.rows[entity] == rows, entity
    for entity in ("/robot/joint/2/q", "/controller/joint/0/uc", "/netem/T1/applied"):
        np.testing.assert_array_equal(split.series(entity)[1], inproc.series(entity)[1], entity)


def _fake_side(steps: int, n: int = 3):
    """What SideRecorder reads of a side node, with a real SignalLog (the robot's signals)."""
    names = ("q", "qdot", "tau_s", "tau_motor", "z1", "v1", "kinetic_energy")
    widths = {name: 0 if name == "kinetic_energy" else n for name in names}
    widths["used_send_tick"] = 0  # the send tick of the sample used (split/results/parts.py: USED)
    return SimpleNamespace(
        log=SignalLog(steps, widths),
        stats=SimpleNamespace(received=0, late=0, rejected={}),
        stop_at=steps,
    ), names


@pytest.mark.slow
def test_a_stopped_logger_never_blocks_the_loop_and_what_it_misses_is_counted(tmp_path):
    scenario = load_scenario(FIG9)
    raw = simulate(scenario)
    steps = raw.steps
    node, names = _fake_side(steps)
    path = tmp_path / "robot.rrd"
    spec = ("side", "robot", raw.resolved, f"save={path}", "live-test", path, 1)
    pipe = live.LivePipe(spec, realtime=True, max_pending=256 << 10)
    recorder = SideRecorder(pipe, "robot")
    os.kill(pipe.pid, signal.SIGSTOP)  # the slowest sink there is: it takes nothing
    spent = np.zeros(steps)  # CPU time of each poll (a busy machine's preemption left out)

    def blocked(*_):
        raise AssertionError("the loop blocked on a stopped logger")

    previous = signal.signal(signal.SIGALRM, blocked)
    signal.alarm(BLOCKED_S)  # a blocking write would never return
    try:
        for k in range(steps):
            node.log.write(k, *(raw.signals[name][k] for name in names), max(k - 150, -1))
            start = time.thread_time()
            recorder.poll(node)
            spent[k] = time.thread_time() - start
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
        os.kill(pipe.pid, signal.SIGCONT)
    report = recorder.close(node)
    # 20 s of rows (~15 kB a window) do not fit in the 1 MiB pipe + 256 kB waiting
    assert report.dropped > 0 and report.dropped_rows == 100 * report.dropped
    assert report.exit_code == 0
    # a window's pickling and write: well under 1 ms of CPU
    windows = spent[WINDOW - 1 :: WINDOW]
    assert np.median(windows) < 1e-3, f"median window poll {np.median(windows) * 1e3:.2f} ms"
    assert spent.max() < 0.02, f"a poll took {spent.max() * 1e3:.1f} ms of CPU"
    got = read_rrd(path)
    ticks, q = got.series("/robot/joint/0/q")
    assert len(ticks) == steps - report.dropped_rows
    np.testing.assert_array_equal(q, raw.signals["q"][ticks, 0])
    assert ticks[0] == 0  # the first windows fit in the pipe and arrived


def test_the_logger_runs_sched_other_at_nice_19():
    read_fd, write_fd = os.pipe()
    pid = live._spawn_logger(read_fd)  # waits for its spec on the pipe
    os.close(read_fd)
    try:
        deadline, nice = time.monotonic() + 30, 0
        while nice != live.NICE and time.monotonic() < deadline:
            time.sleep(0.05)
            stat = Path(f"/proc/{pid}/stat").read_text()
            nice = int(stat.rsplit(")", 1)[1].split()[16])
        assert nice == live.NICE
        assert os.sched_getscheduler(pid) == os.SCHED_OTHER
    finally:
        os.close(write_fd)  # end of file: it exits
        os.waitpid(pid, 0)


@pytest.mark.slow
@pytest.mark.parametrize("command", ["sim", "run"])
def test_rerun_every_keeps_the_ticks_divisible_by_n_in_every_plot(tmp_path, command):
    every, t_end = 10, 1.0
    got = _saved(tmp_path, command, t_end, "--rerun-every", str(every))
    expected = np.arange(0, round(t_end / 1e-3), every)
    for entity in ("/robot/joint/0/q", "/controller/joint/1/uc", "/robot/T2_effective"):
        np.testing.assert_array_equal(got.series(entity)[0], expected, entity)
    np.testing.assert_array_equal(got.series("/energy/S")[0], expected)
    released = got.series("/netem/T1/applied")[0]
    assert released.size > 0 and np.all(released % every == 0)
    assert got.rows["/robot/arm/joints/elbow"] == round(t_end / 1e-3) // 20  # still 50 Hz


@pytest.mark.parametrize("bad", ["0", "-3", "two"])
def test_rerun_every_rejects_a_bad_value_in_one_line(bad, capsys):
    assert cli.main(["sim", str(FIG9), "--rerun", "save", "--rerun-every", bad]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--rerun-every" in err[0], err
