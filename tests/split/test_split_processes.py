"""Split nodes as separate processes: start order, timeouts, interrupts, bad frames."""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time

import numpy as np
import pytest

from tests.split.helpers import ROOT, load_signals, sim
from wavebed.core.run import run_id_from_name
from wavebed.split import wire
from wavebed.transport.base import free_port
from wavebed.transport.zenoh_transport import ZenohTransport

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
    began = time.monotonic()
    proc.communicate(timeout=20)
    assert time.monotonic() - began < 5.0  # every process ends within its 2 s, plus merging
    assert proc.returncode == 130
    assert all(not os.path.exists(f"/proc/{c}") for c in children), "orphan process left"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["ended_by"] == "interrupted"
    assert 0 < summary["steps"] < 60_000
    assert np.isfinite(load_signals(tmp_path)["q"]).all()


def _bad_frames(run_id: int) -> dict[str, bytes]:
    good = wire.Frame(
        channel=wire.Channel.ROBOT_IN,
        run=run_id,
        seq=1,
        send_tick=1,
        release_tick=2,
        payload=np.full(3, 0.05),
    )
    data = wire.encode(good)
    nan = bytearray(data)
    nan[wire.HEADER_SIZE : wire.HEADER_SIZE + 8] = struct.pack("<d", float("nan"))
    version = bytearray(data)
    version[2] = wire.VERSION + 1
    length = bytearray(data)
    length[8:12] = struct.pack("<I", 4)  # claims 4 floats, carries 3
    other = wire.Frame(
        channel=wire.Channel.ROBOT_IN,
        run=run_id ^ 1,
        seq=1,
        send_tick=1,
        release_tick=2,
        payload=np.full(3, 0.05),
    )
    return {
        "run": wire.encode(other),
        "version": bytes(version),
        "length": bytes(length),
        "non_finite": bytes(nan),
    }


def test_bad_frames_are_rejected_counted_and_never_reach_the_plant(tmp_path):
    # Virtual time, so the comparison with the in-process run is exact at every
    # tick; 40 s of simulated time keep the robot busy while frames pour in.
    proxy_port, robot_port = free_port(), free_port()
    run = f"inject-{os.getpid()}"
    overrides = ("--set", "t_end=40")
    proxy_at = f"tcp/127.0.0.1:{proxy_port}"
    procs = [
        start("netem", tmp_path, run, "--listen", proxy_at, *overrides),
        start(
            "robot",
            tmp_path,
            run,
            "--connect",
            proxy_at,
            "--listen",
            f"tcp/127.0.0.1:{robot_port}",
            *overrides,
        ),
    ]
    frames = _bad_frames(run_id_from_name(run))
    sent = 0
    with ZenohTransport((), (f"tcp/127.0.0.1:{robot_port}",)) as attacker:
        time.sleep(1.0)  # the robot is up and waiting for the controller
        procs.append(start("controller", tmp_path, run, "--connect", proxy_at, *overrides))
        while procs[1].poll() is None and sent < 20_000:
            for data in frames.values():
                attacker.publish(f"wavebed/{run}/robot/in", data)
            sent += 1
            time.sleep(0.001)
        results = [finish(p) for p in procs]
    assert [code for code, _ in results] == [0, 0, 0], results
    report = json.loads((tmp_path / "robot.json").read_text())
    rejected = report["packets_rejected"]
    for reason in frames:
        # every kind was sent `sent` times; those that reached the robot while it
        # ran were all rejected for the right reason (measured: hundreds each)
        assert 10 <= rejected[reason] <= sent, (reason, rejected, sent)
    assert sum(rejected.values()) == sum(rejected[r] for r in frames)
    # the plant saw only the proxy's samples: the same bits as in one process
    expected = sim(SCENARIO, tmp_path / "sim", list(overrides))
    got = load_signals(tmp_path)
    for key in ("q", "z1", "tau_s"):
        assert got[key].tobytes() == expected[key].tobytes(), key
