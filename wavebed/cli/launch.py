"""Starting nodes, and ``wavebed run``: three processes, one result directory.

``run_node`` is what ``wavebed robot|controller|netem`` call. ``run_split``
starts the three as child processes on a free loopback port, waits, and
merges ``robot.npz`` and ``controller.npz`` into the same files as
``wavebed sim`` (``summary.json``, ``signals.npz``, ``figure.png``), plus
each process's ``<role>.log``. Ctrl-C or SIGTERM reach every child; none is
left behind.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from wavebed.core.scenario import Scenario, load_scenario
from wavebed.core.schema import ScenarioError
from wavebed.recording import record as recording
from wavebed.split.merge import merge_if_complete
from wavebed.split.realtime import apply_scheduling
from wavebed.split.session import NodeOptions, PeerTimeout, Stop, install_stop_handlers, say
from wavebed.transport.base import free_port

STOP_GRACE_S = 3.0


def run_node(role: str, scenario: Scenario, options: NodeOptions) -> int:
    """Run one node to its end; 0 on success, 1 on a peer timeout, 130 if interrupted."""
    from wavebed.split.session import inbox, join, open_transport

    install_stop_handlers()
    scheduling = None
    if options.mode == "realtime":  # before Zenoh starts its threads, so they inherit it
        scheduling = apply_scheduling(options.realtime, role, log=say)
    with open_transport(options) as transport:
        if role == "netem":
            return _run_proxy(scenario, options, transport, scheduling)
        from wavebed.split.side_runtime import SideNode

        builder = _builder(role)
        from robot_side.robots import load_model

        block, width, status = builder(scenario, load_model(scenario.robot.urdf).nv)
        node = SideNode(role, block, scenario, options, width, status)
        node.scheduling = scheduling
        node.recorder = recording.side_recorder(role, scenario, options)
        subscription = transport.subscribe(inbox(options.run, role))
        try:
            start = join(transport, subscription, role, options, log=say)
        except PeerTimeout as err:
            say(f"{role}: error: {err}")
            return 1
        except (KeyboardInterrupt, Stop):  # Ctrl-C, or SIGTERM (docker stop)
            return 130
        node.run(transport, subscription, start)
        report = node.save()
        if node.recorder is not None:
            node.recorder.close(node)
        say(f"{role}: {report['ended_by']} after {report['ticks']} ticks")
    if options.merge and (summary := merge_if_complete(options.out, scenario)) is not None:
        from wavebed.analysis.results import human_summary

        print(human_summary(summary))
        print(f"  results in {options.out}/")
        recording.log_analysis(options.rerun, options.run, scenario, options.out)
    return {"interrupted": 130, "peer lost": 1, "error": 1}.get(node.ended_by, 0)


def _builder(role: str):
    if role == "robot":
        from robot_side.node import build
    else:
        from controller_side.node import build
    return build


def _run_proxy(scenario: Scenario, options: NodeOptions, transport, scheduling=None) -> int:
    from wavebed.split.proxy import DELAY_OF, Proxy

    proxy = Proxy(scenario, options, scheduling=scheduling)
    recorder = recording.proxy_recorder(proxy, scenario, options, DELAY_OF)
    code = 0
    try:
        proxy.serve(transport)
    except PeerTimeout as err:
        say(f"netem: error: {err}")
        code = 1
    except (KeyboardInterrupt, Stop):  # Ctrl-C, or SIGTERM (docker stop)
        code = 130
    finally:
        proxy.save()
        if recorder is not None:
            recorder.close()
    return code


def run_split(
    scenario_path: Path,
    overrides: list[str],
    options: NodeOptions,
    cpus: dict[str, int] | None = None,
) -> int:
    """``wavebed run``: netem, robot and controller as three processes (``cpus``: each
    role's CPU in real time)."""
    out = options.out
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("robot.npz", "controller.npz", "robot.json", "controller.json", "netem.json"):
        (out / stale).unlink(missing_ok=True)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    common = [str(scenario_path), "--run", options.run, "--out", str(out), "--mode", options.mode]
    common += [f"--set={o}" for o in overrides]
    common += ["--peer-timeout", str(options.peer_timeout), "--margin", str(options.margin)]
    rt = options.realtime
    common += ["--rt", rt.policy, "--rt-priority", str(rt.priority), "--spin", str(rt.spin)]
    if options.zenoh_config:
        common += ["--zenoh-config", options.zenoh_config]
    roles = {
        "netem": ["--listen", endpoint],
        "robot": ["--connect", endpoint],
        "controller": ["--connect", endpoint],
    }
    sinks = recording.child_sinks(options.rerun, out)
    children = {}
    try:
        for role, extra in roles.items():
            log = open(out / f"{role}.log", "w")  # noqa: SIM115 (closed with the child)
            cmd = [sys.executable, "-m", "wavebed.cli", role, *common, *extra]
            cmd += ["--no-merge", "--rerun", sinks[role]]
            if cpus:
                cmd += ["--cpu", str(cpus[role])]
            if not options.status:
                cmd.append("--quiet")
            children[role] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), log)
        codes = _wait_all(children)
    except KeyboardInterrupt:
        _stop_all(children)
        codes = {role: proc.returncode for role, (proc, _) in children.items()}
        codes["interrupted"] = 130
    finally:
        for _, log in children.values():
            log.close()
    scenario = load_scenario(scenario_path, overrides)
    if merge_if_complete(out, scenario) is not None:
        recording.finish_split(options.rerun, options.run, scenario, out)
        return _finish(out, codes)
    say(f"wavebed run: no results; see the logs in {out}/ ({_codes_text(codes)})")
    return 130 if "interrupted" in codes else 1


def _wait_all(children: dict) -> dict[str, int | None]:
    while any(proc.poll() is None for proc, _ in children.values()):
        if any(proc.returncode not in (None, 0) for proc, _ in children.values()):
            time.sleep(STOP_GRACE_S)  # let the others notice and write their results
            _stop_all(children)
            break
        time.sleep(0.05)
    return {role: proc.returncode for role, (proc, _) in children.items()}


def _stop_all(children: dict) -> None:
    """SIGINT every child still running, then SIGKILL what is left after the grace."""
    for proc, _ in children.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + STOP_GRACE_S
    for proc, _ in children.values():
        try:
            proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _finish(out: Path, codes: dict[str, int | None]) -> int:
    summary = (
        json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    )
    failed = {r: c for r, c in codes.items() if c not in (0, None)}
    if failed:
        say(f"wavebed run: failed ({_codes_text(codes)}); partial results in {out}/")
        return 130 if "interrupted" in failed else 1
    return 0 if summary else 1


def _codes_text(codes: dict[str, int | None]) -> str:
    return ", ".join(f"{r} exit {c}" for r, c in codes.items())


def default_run_name(scenario: Scenario) -> str:
    """A run name unique on this host: scenario name, pid and time."""
    return f"{scenario.name}-{os.getpid()}-{int(time.time() * 1000) % 10**8}"


__all__ = ["ScenarioError", "run_node", "run_split"]
