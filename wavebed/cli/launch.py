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

from wavebed.core.run import EndedBy
from wavebed.core.scenario import Scenario, load_scenario
from wavebed.core.schema import ScenarioError
from wavebed.recording import record as recording
from wavebed.split.clock import raise_priority
from wavebed.split.keyfile import load_key, resolve_key_file
from wavebed.split.merge import merge_if_complete
from wavebed.split.session import (
    NodeOptions,
    PeerTimeout,
    Stop,
    ignore_stops,
    install_stop_handlers,
    say,
)
from wavebed.transport.base import free_port

STOP_GRACE_S = 3.0


EXIT_CODE = {  # how a node's run ended → its exit code (README "Exit codes")
    EndedBy.FINISHED: 0,
    EndedBy.DIVERGED: 0,
    EndedBy.PEER_LOST: 1,
    EndedBy.ERROR: 1,
    EndedBy.INTERRUPTED: 130,
}


def run_node(role: str, scenario: Scenario, options: NodeOptions) -> int:
    """Run one node to its end. Exit code: 0 a complete run (finished or diverged),
    1 a peer lost or timed out, an error, or refused as a second robot/controller,
    2 refused for a scenario that differs from the proxy's, 130 interrupted.
    A bad key file raises KeyFileError (bad input, exit 2)."""
    from robot_side.robots import load_model
    from wavebed.split.seal import MacKey
    from wavebed.split.session import open_transport

    key = MacKey(load_key(options.key_file))
    install_stop_handlers()
    if options.mode == "realtime":
        raise_priority()  # before Zenoh starts its threads, so they inherit it
    n_joints = load_model(scenario.robot.urdf).nv
    with open_transport(options) as transport:
        if role == "netem":
            return _run_proxy(scenario, options, transport, key, n_joints)
        from wavebed.split.side_runtime import SideNode

        block, width, status = _builder(role)(scenario, n_joints)
        node = SideNode(role, block, scenario, options, width, status, key=key)
        node.recorder = recording.side_recorder(role, scenario, options)
        refused = _join_and_run(role, node, scenario, options, transport)
        if refused is not None:
            return refused
    if options.merge and (summary := merge_if_complete(options.out, scenario)) is not None:
        from wavebed.analysis.results import human_summary

        print(human_summary(summary))
        print(f"  results in {options.out}/")
        recording.log_analysis(options.rerun, options.run, scenario, options.out)
    return EXIT_CODE[node.ended_by]


def _join_and_run(role: str, node, scenario: Scenario, options: NodeOptions, transport):
    """Join a session and run the side; an exit code if it never ran, else None."""
    from wavebed.split.handshake import canonical_scenario, hex_id
    from wavebed.split.seal import SENDER_OF_ROLE
    from wavebed.split.session import Postman, Refused, inbox, new_instance_id
    from wavebed.split.side_join import join

    subscription = transport.subscribe(inbox(options.run, role))
    postman = Postman.of(transport, node.inbox.key, SENDER_OF_ROLE[role], new_instance_id())
    canonical = canonical_scenario(scenario, options.mode)
    try:
        start = join(role, canonical, postman, subscription, node.inbox, options, say)
    except Refused as err:
        say(str(err))
        return err.code
    except PeerTimeout as err:
        say(f"{role}: error: {err}")
        return 1
    except (KeyboardInterrupt, Stop):  # Ctrl-C, or SIGTERM (docker stop)
        return 130
    node.run(postman, subscription, start)
    ignore_stops()  # e.g. the SIGINT of `wavebed run` after the proxy's ABORTED ended the run
    report = node.save()
    if node.recorder is not None:
        node.recorder.close(node)
    session = hex_id(start.session)
    say(f"{role}: {report['ended_by']} after {report['ticks']} ticks (session {session})")
    return None


def _builder(role: str):
    if role == "robot":
        from robot_side.node import build
    else:
        from controller_side.node import build
    return build


def _run_proxy(scenario: Scenario, options: NodeOptions, transport, key, n_joints: int) -> int:
    from wavebed.split.proxy import DELAY_OF, Proxy

    proxy = Proxy(scenario, options, key, n_joints)
    recorder = recording.proxy_recorder(proxy, scenario, options, DELAY_OF)
    code = 0
    try:
        proxy.serve(transport)
        code = EXIT_CODE[proxy.ended_by]
    except PeerTimeout as err:
        say(f"netem: error: {err}")
        code = 1
    except (KeyboardInterrupt, Stop):  # Ctrl-C, or SIGTERM (docker stop)
        code = 130
    finally:
        ignore_stops()
        proxy.save()
        if recorder is not None:
            recorder.close()
    return code


def run_split(scenario_path: Path, overrides: list[str], options: NodeOptions) -> int:
    """``wavebed run``: netem, robot and controller as three processes."""
    out = options.out
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("robot.npz", "controller.npz", "robot.json", "controller.json", "netem.json"):
        (out / stale).unlink(missing_ok=True)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    common = [str(scenario_path), "--run", options.run, "--out", str(out), "--mode", options.mode]
    common += [f"--set={o}" for o in overrides]
    common += ["--peer-timeout", str(options.peer_timeout), "--margin", str(options.margin)]
    if options.zenoh_config:
        common += ["--zenoh-config", options.zenoh_config]
    key_file = resolve_key_file(options.key_file)  # made once, shared by the three
    load_key(key_file)  # a bad key file: one line, exit 2, before any child starts
    common += ["--key-file", str(key_file)]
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
