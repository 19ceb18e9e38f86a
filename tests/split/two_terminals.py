"""A live run as a user starts one in two terminals: three separate `wavebed` processes."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from tests.split.helpers import ROOT
from wavebed.transport.base import free_port

ROLES = ("netem", "robot", "controller")


@dataclass
class Node:
    role: str
    proc: subprocess.Popen

    def finish(self, timeout: float = 60) -> tuple[int, str]:
        """(exit code, everything it printed)."""
        out, _ = self.proc.communicate(timeout=timeout)
        return self.proc.returncode, out


def start_node(role: str, scenario: Path, run: str, out: Path, *args: str) -> Node:
    cmd = [sys.executable, "-m", "wavebed.cli", role, str(scenario), "--run", run]
    cmd += ["--out", str(out), *args]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    return Node(role, proc)


def start_session(
    scenario: Path, outs: dict[str, Path] | Path, *args: str, name: str = "two"
) -> list[Node]:
    """netem, robot and controller on a fresh loopback port, each with its ``--out``."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    run = f"{name}-{os.getpid()}-{free_port()}"
    where = outs if isinstance(outs, dict) else dict.fromkeys(ROLES, outs)
    return [
        start_node(
            role,
            scenario,
            run,
            where[role],
            "--listen" if role == "netem" else "--connect",
            endpoint,
            *args,
        )
        for role in ROLES
    ]


def finish_session(nodes: list[Node], timeout: float = 60) -> dict[str, tuple[int, str]]:
    return {node.role: node.finish(timeout) for node in nodes}
