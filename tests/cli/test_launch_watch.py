"""``wavebed run`` watches its children: a proxy that never exits is stopped, not waited for.

Found while merging: a real-time netem blocked in a timed queue wait for minutes
after both sides had finished, and ``wavebed run`` waited with it.
"""

from __future__ import annotations

import subprocess
import sys
import time

from wavebed.cli.launch import Child, watch_children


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
