"""``wavebed run``'s nodes as forks (wavebed.cli.forked): a fork runs the command it
is given and ends as that command ends, with Popen's conventions; where a fork is
unsafe the node is a new interpreter (docs/decisions/0003-forked-nodes.md).

The forks are made by a fresh interpreter (``_driver``): this test session has
imported rerun-sdk, whose threads make a fork unsafe in it.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading

import pytest

from tests.split.helpers import ROOT
from wavebed.cli.forked import ForkedNode, fork_is_safe, start_node

FIG9 = str(ROOT / "scenarios" / "paper_fig9.toml")
DRIVER = """\
import json, signal, subprocess, sys, time
from pathlib import Path
from wavebed.cli.forked import ForkedNode, start_node
log = open(sys.argv[1], "w")
out = Path(sys.argv[1]).with_name("out")
def long_sim():  # a fork busy for minutes (an hour of simulated time)
    node = start_node(["sim", sys.argv[2], "--out", str(out), "--set=t_end=3600"], log)
    deadline = time.monotonic() + 60
    while not out.exists() and time.monotonic() < deadline:  # until it simulates
        time.sleep(0.05)
    return node
"""


def _driver(tmp_path, body: str) -> tuple[dict, str, str]:
    """Run ``body`` after DRIVER in a new interpreter: the JSON it printed last, the
    node's log, and the interpreter's whole stdout."""
    log = tmp_path / "node.log"
    cmd = [sys.executable, "-c", DRIVER + body, str(log), FIG9]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.splitlines()[-1]), log.read_text(), done.stdout


@pytest.mark.slow
def test_a_fork_ends_with_its_commands_exit_code_and_writes_its_output_to_the_log(tmp_path):
    body = """
node = start_node(["check", sys.argv[2]], log)
print(json.dumps({"forked": isinstance(node, ForkedNode), "code": node.wait(120)}))
"""
    result, log, _ = _driver(tmp_path, body)
    assert result == {"forked": True, "code": 0}
    assert "Cor. 1" in log  # `wavebed check`'s verdict, written by the fork


def test_a_fork_given_bad_input_exits_2_with_the_one_line_error_in_its_log(tmp_path):
    body = """
node = start_node(["sim", sys.argv[1] + ".missing.toml"], log)
print(json.dumps({"code": node.wait(120)}))
"""
    result, log, _ = _driver(tmp_path, body)
    assert result == {"code": 2}
    last = log.splitlines()[-1]
    assert last.startswith("wavebed: error:") and "missing.toml" in last


@pytest.mark.slow
def test_ctrl_c_to_a_fork_ends_it_as_interrupted(tmp_path):
    body = """
node = long_sim()
node.send_signal(signal.SIGINT)
print(json.dumps({"code": node.wait(60)}))
"""
    result, log, _ = _driver(tmp_path, body)
    assert result == {"code": 130}, log  # the command's own Ctrl-C path, as in a terminal
    assert (tmp_path / "out" / "summary.json").exists()  # it wrote what it had


@pytest.mark.slow
def test_a_killed_fork_reports_minus_the_signal_as_popen_does(tmp_path):
    body = """
node = long_sim()
try:
    node.wait(timeout=0.2)
    timed_out = False
except subprocess.TimeoutExpired:
    timed_out = True
running = node.poll() is None
name = Path(f"/proc/{node.pid}/comm").read_text().strip()
node.kill()
code = node.wait(60)
node.kill()  # a second kill of an ended node does nothing
print(json.dumps({"timed_out": timed_out, "running": running, "code": code, "name": name}))
"""
    result, _, _ = _driver(tmp_path, body)
    # its name in top and pgrep: "wavebed-" and the command (its command line is the launcher's)
    assert result == {"timed_out": True, "running": True, "code": -9, "name": "wavebed-sim"}


@pytest.mark.slow
def test_what_the_launcher_had_not_flushed_is_written_once(tmp_path):
    # Buffered output of the parent would be written by the parent and by each
    # child, unless flushed before the fork.
    body = """
sys.stdout.write("before the fork\\n")  # stdout is a pipe: block-buffered
code = start_node(["check", sys.argv[2]], log).wait(120)
print(json.dumps({"code": code}))
"""
    result, log, stdout = _driver(tmp_path, body)
    assert result == {"code": 0}
    assert "before the fork" not in log
    assert stdout.count("before the fork") == 1


@pytest.mark.slow
def test_with_a_thread_running_a_node_is_a_new_interpreter_and_no_fork_is_made(tmp_path):
    release = threading.Event()
    thread = threading.Thread(target=release.wait)
    thread.start()
    try:
        assert not fork_is_safe()
        with open(tmp_path / "node.log", "w") as log:
            with pytest.raises(RuntimeError, match="unsafe"):
                ForkedNode(["check", FIG9], log).start()
            node = start_node(["check", FIG9], log)
            assert isinstance(node, subprocess.Popen)
            assert node.wait(timeout=120) == 0
    finally:
        release.set()
        thread.join()
    assert "Cor. 1" in (tmp_path / "node.log").read_text()


@pytest.mark.slow
def test_after_a_zenoh_session_a_node_is_a_new_interpreter(tmp_path):
    # A Zenoh session leaves its runtime's threads behind after close (measured: 1 task
    # before, 4 after): a fork would copy their locks, not their threads.
    body = """
import zenoh
zenoh.open(zenoh.Config()).close()
node = start_node(["check", sys.argv[2]], log)
print(json.dumps({"forked": isinstance(node, ForkedNode), "code": node.wait(120)}))
"""
    result, log, _ = _driver(tmp_path, body)
    assert result == {"forked": False, "code": 0}
    assert "Cor. 1" in log
