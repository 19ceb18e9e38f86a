"""Real time, a peer dies: the robot goes safe, ends by its timeout, keeps its results."""

from __future__ import annotations

import json
import os
import signal
import time

import numpy as np

from tests.split.helpers import ROOT
from tests.split.test_split_processes import finish, start
from wavebed.transport.base import free_port

SCENARIO = ROOT / "scenarios" / "paper_fig8.toml"


def test_killing_the_controller_puts_the_robot_in_safe_mode_and_it_exits_cleanly(tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    run = f"kill-{os.getpid()}"
    common = ("--mode", "realtime", "--set", "t_end=60", "--set", "robot.watchdog=0.1")
    robot_args = ("--peer-timeout", "2", *common)
    proxy = start("netem", tmp_path, run, "--listen", endpoint, "--peer-timeout", "5", *common)
    robot = start("robot", tmp_path, run, "--connect", endpoint, *robot_args)
    controller = start("controller", tmp_path, run, "--connect", endpoint, *common)
    time.sleep(9.0)  # start-up, join, 0.5 s to the epoch, then > 6 s of ticks (a checkpoint)
    os.kill(controller.pid, signal.SIGKILL)  # no goodbye: it just vanishes
    killed_at = time.monotonic()
    code, out = finish(robot, timeout=30)
    waited = time.monotonic() - killed_at
    assert code == 1 and "no sample from the proxy" in out, out
    assert waited < 2.0 + 1.5 + 2.0  # peer timeout + one status second + slack
    report = json.loads((tmp_path / "robot.json").read_text())
    assert report["ended_by"] == "peer lost"
    with np.load(tmp_path / "robot.npz") as robot_part:
        rows = robot_part["q"].shape[0]
        safe = robot_part["safe_mode"]
        assert rows == report["ticks"] and rows > 6000
        assert np.isfinite(robot_part["q"]).all()
        # safe mode since the watchdog saw the stream stop, to the end
        assert safe[-1] == 1.0 and safe[: rows - 2500].min() == 0.0
        entered = int(np.argmax(safe > 0.5))
        assert rows - entered >= 2000  # at least the 2 s of peer timeout in safe mode
    # the killed controller left its last 5 s checkpoint, complete and readable
    with np.load(tmp_path / "controller.npz") as part:
        assert part["uc"].shape[0] >= 5000 and np.isfinite(part["uc"]).all()
    assert json.loads((tmp_path / "controller.json").read_text())["ticks"] >= 5000
    proxy.send_signal(signal.SIGINT)
    finish(proxy, timeout=10)
