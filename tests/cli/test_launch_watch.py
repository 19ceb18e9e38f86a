"""``wavebed run`` watches its children: a proxy that never exits is stopped, not waited for.

Found while merging: a real-time netem blocked in a timed queue wait for minutes
after both sides had finished, and ``wavebed run`` waited with it.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

from wavebed.cli.launch import Child, _exit_code, watch_children


def _child(code: str, log) -> Child:
    return Child(subprocess.Popen([sys.executable, "-c", code], stdout=log, stderr=log), log)


def test_a_proxy_still_running_after_both_sides_ended_is_stopped_within_its_grace(tmp_path):
    with open(tmp_path / "netem.log", "w") as log:
        children = {
            "netem": _child("import time; time.sleep(120)", log),
            "robot": _child("pass", log),
            "controller": _child("pass", log),
        }
        began = time.monotonic()
        failed = watch_children(children, proxy_grace_s=0.5)
        took = time.monotonic() - began
    assert failed == "netem"
    assert children["netem"].proc.poll() is not None  # stopped, nothing left behind
    assert took < 10, took  # the grace plus the stop, not the proxy's 120 s


def test_children_that_all_end_are_not_stopped(tmp_path):
    with open(tmp_path / "log", "w") as log:
        children = {role: _child("pass", log) for role in ("netem", "robot", "controller")}
        assert watch_children(children, proxy_grace_s=0.5) is None
    assert all(c.proc.returncode == 0 for c in children.values())


def _children(tmp_path, codes: dict[str, str]) -> dict[str, Child]:
    """A child per role, each with its own ``<role>.log`` (the launcher's layout)."""
    return {role: _child(code, open(tmp_path / f"{role}.log", "w")) for role, code in codes.items()}


def test_the_node_whose_block_failed_is_named_not_the_peer_it_stopped(tmp_path, capsys):
    """The robot, stopped by its peer's END, exits 130 first; the controller, whose
    report says its block failed, exits 1 later: the controller is the one to blame."""
    error = "at tick 501: ValueError: boom"
    (tmp_path / "controller.json").write_text(json.dumps({"error": error}))
    children = _children(
        tmp_path,
        {
            "netem": "import time; time.sleep(0.6)",
            "robot": "raise SystemExit(130)",
            "controller": "import time; time.sleep(0.4); raise SystemExit(1)",
        },
    )
    assert watch_children(children, proxy_grace_s=5) == "controller"
    said = capsys.readouterr().err
    assert f"the controller failed (exit 1): error {error}; its traceback: " in said, said
    assert "robot failed" not in said


def test_a_killed_node_is_named_before_the_peers_that_lost_it(tmp_path, capsys):
    children = _children(
        tmp_path,
        {
            "netem": "raise SystemExit(1)",
            "robot": "import os, signal; os.kill(os.getpid(), signal.SIGKILL)",
            "controller": "import time; time.sleep(0.3); raise SystemExit(1)",
        },
    )
    assert watch_children(children, proxy_grace_s=5) == "robot"
    assert "the robot failed (killed by SIGKILL)" in capsys.readouterr().err


def test_a_node_another_process_stopped_ends_the_run_interrupted_a_lost_one_failed(tmp_path):
    all_130 = {"netem": 130, "robot": 130, "controller": 130}
    stopped = {"ended_by": "interrupted"}
    assert _exit_code(all_130, "netem", False, stopped, tmp_path) == 130  # `kill -TERM` of one
    lost = {"ended_by": "peer lost"}  # stalled, lost by the proxy, stopped by the launcher
    assert _exit_code({**all_130, "netem": 1}, "controller", False, lost, tmp_path) == 1
    assert _exit_code({**all_130, "robot": -9}, "robot", False, stopped, tmp_path) == 1
    assert _exit_code({**all_130, "netem": 2}, "netem", False, None, tmp_path) == 2
    assert _exit_code(all_130, None, True, stopped, tmp_path) == 130  # the user's Ctrl-C
    assert _exit_code(all_130, "controller", False, None, tmp_path) == 130  # before tick 0
    # the proxy stopped after the sides' last tick, while it forwarded what was in flight
    finished = {"ended_by": "finished"}
    assert (
        _exit_code({**all_130, "robot": 0, "controller": 0}, "netem", False, finished, tmp_path)
        == 130
    )
