"""Split nodes as separate processes: start order, timeouts, interrupts (forgery: test_forgery)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tests.split.helpers import ROOT, load_signals, sim
from wavebed.transport.base import free_port

SCENARIO = ROOT / "scenarios" / "paper_fig8.toml"


def start(role: str, out, run: str, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "wavebed.cli", role, str(SCENARIO), "--run", run]
    cmd += ["--out", str(out), "--quiet", *extra]
    return subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def finish(proc: subprocess.Popen, timeout: float = 60) -> tuple[int, str]:
    out, _ = proc.communicate(timeout=timeout)
    return proc.returncode, out


@pytest.mark.slow
@pytest.mark.parametrize("order", [("robot", "controller"), ("controller", "robot")])
def test_sides_join_in_either_order_and_merge_results(order, tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    run = f"order-{order[0]}-{os.getpid()}"
    overrides = ("--set", "t_end=1")
    first = start(order[0], tmp_path, run, "--connect", endpoint, *overrides)
    time.sleep(1.0)  # the first side waits alone, for the proxy too
    proxy = start("netem", tmp_path, run, "--listen", endpoint, *overrides)
    time.sleep(0.5)
    second = start(order[1], tmp_path, run, "--connect", endpoint, *overrides)
    results = [finish(p) for p in (first, second, proxy)]
    assert [code for code, _ in results] == [0, 0, 0], results
    expected = sim(SCENARIO, tmp_path / "sim", list(overrides))
    got = load_signals(tmp_path)
    assert got["q"].tobytes() == expected["q"].tobytes()


@pytest.mark.slow
def test_a_side_whose_peer_never_comes_exits_with_a_clear_error(tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    run = f"lonely-{os.getpid()}"
    proxy = start("netem", tmp_path, run, "--listen", endpoint, "--peer-timeout", "4")
    robot = start("robot", tmp_path, run, "--connect", endpoint, "--peer-timeout", "3")
    began = time.monotonic()
    code, out = finish(robot, timeout=30)
    assert code == 1
    assert "controller did not join" in out and "Traceback" not in out
    assert time.monotonic() - began < 15  # 3 s timeout plus start-up
    proxy_code, proxy_out = finish(proxy, timeout=30)
    assert proxy_code == 1 and "controller did not join" in proxy_out


def _text(path) -> str:
    try:
        return path.read_text()
    except OSError:
        return ""


def _children_of(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            text = f.read()
    except OSError:
        return []
    return [int(p) for p in text.split()]


ROLES_LOGS = ("netem", "robot", "controller")


@pytest.mark.slow
def test_interrupting_wavebed_run_leaves_no_process_and_a_readable_partial_result(tmp_path):
    cmd = [sys.executable, "-m", "wavebed.cli", "run", str(SCENARIO), "--mode", "realtime"]
    cmd += ["--out", str(tmp_path), "--quiet", "--set", "t_end=60"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60
    while "joined" not in _text(tmp_path / "netem.log") or len(_children_of(proc.pid)) < 3:
        assert time.monotonic() < deadline, "the three processes did not start and join"
        time.sleep(0.1)
    children = _children_of(proc.pid)
    time.sleep(2.5)  # the run is under way (START epoch + 2 s)
    proc.send_signal(signal.SIGINT)
    said = proc.communicate(timeout=60)[0].decode(errors="replace")  # the merge: load-bound
    assert proc.returncode == 130
    assert all(not os.path.exists(f"/proc/{c}") for c in children), "orphan process left"
    logs = {name: _text(tmp_path / f"{name}.log")[-1500:] for name in ROLES_LOGS}
    assert (tmp_path / "summary.json").exists(), (said, logs)  # what went wrong, if it did
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["ended_by"] == "interrupted"
    assert 0 < summary["steps"] < 60_000
    # every node ended by itself within the launcher's grace (else SIGKILL: no final report)
    assert summary["merge"] == {"netem_report": True, "checkpoints": []}, summary["merge"]
    assert np.isfinite(load_signals(tmp_path)["q"]).all()
