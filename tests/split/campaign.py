"""The interruption campaign: seeded cases, each a short session interrupted once.

A case is drawn from ``(seed, index)`` alone (:func:`draw`), so any case of a
campaign can be run again by itself. It starts ``wavebed sim``, ``wavebed run``
or the three nodes of the two-terminal layout on ``paper_fig9``, waits a
random fraction of the session's life (:data:`LIFE_S`, or what the benchmark
measured), sends one signal, waits for every process to end and judges what
is left (:mod:`tests.split.campaign_checks`).

Kinds (:data:`KINDS`): ``run:SIG`` and ``sim:SIG`` signal the command itself
(to its pid, or to its process group as Ctrl-C in a terminal does);
``node:SIG`` one node the launcher forked; ``two:SIG`` one of the three
commands of the two-terminal layout. ``SIGSTOP`` holds the process
0.2-3 s, then ``SIGCONT``.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tests.split.campaign_checks import Evidence, judge
from tests.split.campaign_facts import read_phases
from tests.split.campaign_procs import (
    FORKED_NAMES,
    Output,
    Proc,
    Tree,
    start,
    wavebed_command,
)
from tests.split.helpers import ROOT

SCENARIO = "paper_fig9"
SIGNALS = ("SIGINT", "SIGTERM")
NODE_SIGNALS = ("SIGINT", "SIGTERM", "SIGKILL", "SIGSTOP")
KINDS = tuple(
    [f"run:{s}" for s in SIGNALS]
    + [f"sim:{s}" for s in SIGNALS]
    + [f"node:{s}" for s in NODE_SIGNALS]
    + [f"two:{s}" for s in NODE_SIGNALS]
)
ROLES = ("netem", "robot", "controller")
SIM_T_END = 150.0  # s of ticks: `wavebed sim` runs ~60 000 ticks/s, so ~2.5 s of loop
VIRTUAL_T_END = 10.0  # a split virtual run: ~2 s of loop, a checkpoint at 5 s of ticks
# real time: 6 s has a checkpoint (at 5 s) a SIGKILL can keep; drawn one time in three
REALTIME_T_END = (3.0, 3.0, 6.0)
PEER_TIMEOUT_S = {"run": 6.0, "two": 8.0}  # three interpreters on two busy cores join slowly
ENDED_WITHIN_S = 60.0  # after the signal (and the SIGSTOP's hold): a case that runs on hangs
LEFT_WITHIN_S = 5.0  # a process still alive this long after the case's commands ended
# each configuration's life in s (start to the last exit, uninterrupted) on the 2-core VM
# with two other jobs running; the benchmark measures them again (--calibrate)
LIFE_S = {
    "sim-virtual": 4.0,
    "run-virtual": 3.5,
    "run-realtime-3": 5.0,
    "run-realtime-6": 8.0,
    "two-virtual": 5.0,
    "two-realtime-3": 7.0,
    "two-realtime-6": 10.0,
}


@dataclass(frozen=True)
class Case:
    """One interruption: what runs, what is signalled, how, and when."""

    seed: int
    index: int
    layout: str  # run | sim | node | two
    signal: str  # SIGINT | SIGTERM | SIGKILL | SIGSTOP
    target: str  # command | netem | robot | controller
    delivery: str  # pid | group (Ctrl-C in a terminal signals the whole group)
    transport: str  # zenoh | udp (sim: none)
    mode: str  # virtual | realtime
    t_end: float
    fraction: float  # of the configuration's life, when the signal is sent
    hold_s: float  # SIGSTOP: how long the process stays stopped
    figure: bool

    @property
    def kind(self) -> str:
        return f"{self.layout}:{self.signal}"

    @property
    def config(self) -> str:
        """The key of the configuration's life in :data:`LIFE_S`."""
        family = "run" if self.layout == "node" else self.layout
        if self.mode == "virtual":
            return f"{family}-virtual"
        return f"{family}-realtime-{self.t_end:g}"

    def describe(self) -> str:
        what = self.target if self.layout in ("node", "two") else self.delivery
        hold = f" {self.hold_s:.1f}s" if self.signal == "SIGSTOP" else ""
        return (
            f"#{self.index} {self.kind}{hold} -> {what}, {self.mode} {self.transport} "
            f"t_end={self.t_end:g}, at {self.fraction:.2f} of its life"
        )


def draw(seed: int, index: int, quick: bool = False) -> Case:
    """Case ``index`` of the campaign ``seed``: every run of 12 consecutive indices
    holds every kind once (their order shuffled by the seed), the rest drawn.
    ``quick``: real-time sessions of the shortest ``t_end`` only (the test suite's)."""
    order = list(KINDS)
    random.Random(f"{seed}-kinds-{index // len(KINDS)}").shuffle(order)
    layout, sig = order[index % len(KINDS)].split(":")
    rng = random.Random(f"{seed}-case-{index}")
    mode = "virtual" if layout == "sim" or rng.random() < 0.5 else "realtime"
    t_end = {"sim": SIM_T_END}.get(layout, VIRTUAL_T_END)
    if mode == "realtime":
        t_end = rng.choice(REALTIME_T_END[:1] if quick else REALTIME_T_END)
    # a fifth of the cases in the last 20 % of the life: the final save and the merge
    fraction = rng.uniform(0.8, 1.0) if rng.random() < 0.3 else rng.uniform(0.0, 1.0)
    return Case(
        seed=seed,
        index=index,
        layout=layout,
        signal=sig,
        target=rng.choice(ROLES) if layout in ("node", "two") else "command",
        delivery=rng.choice(("pid", "group")) if layout in ("run", "sim") else "pid",
        transport="-" if layout == "sim" else rng.choice(("zenoh", "udp")),
        mode=mode,
        t_end=t_end,
        fraction=fraction,
        hold_s=rng.uniform(0.2, 3.0) if sig == "SIGSTOP" else 0.0,
        figure=rng.random() < 0.25,
    )


def commands(case: Case, out: Path, key_file: Path, port: int) -> dict[str, list[str]]:
    """The command lines a case starts, by name (``command``, or the three roles)."""
    wavebed = wavebed_command()
    base = [SCENARIO, "--out", str(out), "--quiet", "--set", f"t_end={case.t_end:g}"]
    if not case.figure:
        base.append("--no-figure")
    if case.layout == "sim":
        return {"command": [*wavebed, "sim", *base]}
    base += ["--mode", case.mode, "--transport", case.transport, "--key-file", str(key_file)]
    if case.layout == "node" or case.layout == "run":
        return {"command": [*wavebed, "run", *base, "--peer-timeout", str(PEER_TIMEOUT_S["run"])]}
    scheme = "udp" if case.transport == "udp" else "tcp"
    endpoint = f"{scheme}/127.0.0.1:{port}"
    run = f"campaign-{case.seed}-{case.index}-{os.getpid()}"
    base += ["--run", run, "--peer-timeout", str(PEER_TIMEOUT_S["two"])]
    return {
        role: [*wavebed, role, *base, "--listen" if role == "netem" else "--connect", endpoint]
        for role in ROLES
    }


def prepare(work: Path) -> tuple[Path, np.ndarray]:
    """A campaign's run key (``work/key``) and the reference: ``q`` of the uninterrupted
    ``wavebed sim`` of :data:`SIM_T_END` s (every shorter run's ticks are its first)."""
    from wavebed.split.protocol.keyfile import create_key_file

    key = work / "key"
    if not key.exists():
        create_key_file(key)
    ref = work / "reference"
    if not (ref / "signals.npz").exists():
        cmd = [*wavebed_command(), "sim", SCENARIO, "--out", str(ref), "--quiet", "--no-figure"]
        subprocess.run([*cmd, "--set", f"t_end={SIM_T_END:g}"], cwd=ROOT, check=True, timeout=300)
    with np.load(ref / "signals.npz") as data:
        return key, np.asarray(data["q"])


def run_case(
    case: Case, work: Path, key_file: Path, life_s: float, reference: np.ndarray | None = None
) -> dict[str, Any]:
    """Run one case in ``work/case<index>``; its record (the case, what happened, the verdict)."""
    from wavebed.transport.base import free_port

    out = work / f"case{case.index:04d}"
    port = free_port("udp" if case.transport == "udp" else "tcp")
    phases = work / f"case{case.index:04d}.phases"  # each process's own times (mark_phase)
    env = {**os.environ, "WAVEBED_PHASE_LOG": str(phases)}
    cmds = commands(case, out, key_file, port)
    procs = {name: start(cmd, ROOT, env) for name, cmd in cmds.items()}
    began, began_wall = time.monotonic(), time.time()
    outputs = {name: Output(p) for name, p in procs.items()}
    tree = Tree(list(procs.values())).start()
    sent: dict[str, Any] = {}
    try:
        sent = _interrupt(case, procs, tree, began, case.fraction * life_s, phases)
        hung = not _wait_all(procs, ENDED_WITHIN_S + case.hold_s)
        ended = time.monotonic()
        lingered, left = _left_behind(tree)
    finally:
        tree.stop()
        killed = tree.kill_all()
        for p in procs.values():
            _reap(p)
    evidence = Evidence(
        case=case,
        out=out,
        codes={name: p.returncode for name, p in procs.items()},
        outputs={name: (o.text("stdout"), o.text("stderr")) for name, o in outputs.items()},
        sent=sent,
        began_wall=began_wall,
        wall_s=ended - began,
        hung=hung,
        lingered=[f"{tree.name(p)}({p.pid})" for p in lingered],
        left=[f"{tree.name(p)}({p.pid})" for p in left],
        killed=[f"{tree.name(p)}({p.pid})" for p in killed],
        reference=reference,
        gone_wall=_gone_wall(tree, procs, began, began_wall),
        phases=read_phases(phases),
    )
    verdict = judge(evidence)
    record = {"case": asdict(case), "kind": case.kind, "describe": case.describe(), **verdict}
    return {**record, "outputs": evidence.outputs}


def _gone_wall(tree: Tree, procs: dict, began: float, began_wall: float) -> dict[str, float]:
    """When each command and each forked node was last seen alive (wall-clock s)."""
    names = {p.pid: name for name, p in procs.items()}
    gone = {}
    for proc, seen in tree.last_alive.items():
        name = names.get(proc.pid) or FORKED_NAMES.get(tree.name(proc))
        if name is not None:
            gone[name] = began_wall + seen - began
    return gone


def save_outputs(out: Path, outputs: dict[str, tuple[str, str]]) -> None:
    """What each process of a case printed, as ``out/campaign-<name>.<stream>.txt``."""
    out.mkdir(parents=True, exist_ok=True)
    for name, streams in outputs.items():
        for stream, text in zip(("stdout", "stderr"), streams, strict=True):
            if text:
                (out / f"campaign-{name}.{stream}.txt").write_text(text)


def _interrupt(
    case: Case, procs: dict, tree: Tree, began: float, after_s: float, phases: Path
) -> dict:
    """Wait ``after_s`` from ``began`` (monotonic s), and at least until a process of the
    case marked its first phase in ``phases`` (wavebed's code runs, its stop handlers in
    place: before that the interpreter is still starting, and its own Ctrl-C is Python's,
    not wavebed's), then send the case's signal; what was sent, when (``after_s``: from
    the case's start; ``wall``: time.time())."""
    at = began + after_s
    while time.monotonic() < at or not (phases.exists() and phases.stat().st_size):
        if all(p.poll() is not None for p in procs.values()):
            return {"sent": False, "why": "every process had ended"}
        time.sleep(0.005)
    target = _target(case, procs, tree)
    if target is None:
        return {"sent": False, "why": f"no {case.target} process to signal"}
    signum = signal.Signals[case.signal]
    now = time.monotonic()
    sent = {"sent": True, "pid": target.pid, "name": tree.name(target), "wall": time.time()}
    sent["after_s"] = round(now - began, 3)
    if case.delivery == "group":
        try:
            os.killpg(target.pid, signum)  # the case started it as its session's leader
        except ProcessLookupError:
            return {"sent": False, "why": "its process group had ended"}
    elif not target.signal(signum):
        return {"sent": False, "why": f"{target.name} had ended"}
    if signum == signal.SIGSTOP:
        time.sleep(case.hold_s)
        target.signal(signal.SIGCONT)
        sent["resumed_wall"] = time.time()
    return sent


def _target(case: Case, procs: dict, tree: Tree, wait_s: float = 20.0) -> Proc | None:
    """The process the case signals; a forked node is waited for until it exists."""
    if case.layout in ("run", "sim", "two"):
        tree.poll()
        return tree.find(procs["command" if case.layout != "two" else case.target].pid)
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline and procs["command"].poll() is None:
        tree.poll()
        node = tree.node(case.target)
        if node is not None:
            return node
        time.sleep(0.005)
    return None


def _wait_all(procs: dict, within_s: float) -> bool:
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        if all(p.poll() is not None for p in procs.values()):
            return True
        time.sleep(0.01)
    return False


def _left_behind(tree: Tree) -> tuple[list[Proc], list[Proc]]:
    """The case's processes alive once its commands ended, and those of them still
    alive :data:`LEFT_WITHIN_S` later."""
    tree.poll()
    deadline = time.monotonic() + LEFT_WITHIN_S
    alive = tree.alive()
    first = list(alive)
    while alive and time.monotonic() < deadline:
        time.sleep(0.05)
        alive = tree.alive()
    return first, alive


def _reap(proc) -> None:
    try:
        proc.wait(timeout=5)
    except Exception:
        proc.kill()
        proc.wait()
