"""What every node shares: options, keys, sealed sending, liveness (docs/ARCHITECTURE.md "Sessions
and the wire").

SIGINT and SIGTERM: the one rule of :mod:`wavebed.core.stops`.

Topology (docs/ARCHITECTURE.md "Blocks and nodes"): the robot and the controller each talk to the
netem proxy only. Each process has one inbox key and one outbox key:

    robot      publishes wavebed/<run>/robot/out,      reads wavebed/<run>/robot/in
    controller publishes wavebed/<run>/controller/out, reads wavebed/<run>/controller/in
    netem      reads wavebed/<run>/*/out, publishes both inboxes

Every message is sealed under the run key (:mod:`wavebed.split.seal`). A
session (:mod:`wavebed.split.side_join`, :mod:`wavebed.split.proxy_join`)
is one proxy, one robot and one controller with the same scenario; the
proxy's random session id is in every frame after START.
"""

from __future__ import annotations

import os
import secrets
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wavebed.core.run import run_hex
from wavebed.split.realtime import RealtimeOptions
from wavebed.split.seal import TRAILER_SIZE, Kind, MacKey, Sealer, Sender
from wavebed.split.wire import Channel

ROLES = ("robot", "controller")
IN_CHANNEL = {"robot": Channel.ROBOT_IN, "controller": Channel.CONTROLLER_IN}
OUT_CHANNEL = {"robot": Channel.ROBOT_OUT, "controller": Channel.CONTROLLER_OUT}
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
TRANSPORTS = ("zenoh", "udp")
DEFAULT_ENDPOINTS = {"zenoh": DEFAULT_ENDPOINT, "udp": "udp/127.0.0.1:7447"}
KEY_ROOT = "wavebed"
_FORBIDDEN = set("/*$?#")


class PeerTimeout(RuntimeError):
    """A peer did not join, or stopped answering, within the timeout."""


class Refused(RuntimeError):
    """The proxy refused this side (``code``: the exit code to end with)."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class NodeOptions:
    """How a node runs; built once from the command line.

    mode: ``virtual`` (deterministic, as fast as possible) or ``realtime``.
    run: the run name; keys and the recording id derive from it.
    transport: ``zenoh`` or ``udp`` (wavebed.transport.udp_nodes, docs/ARCHITECTURE.md "Sessions and
    the wire"). listen / connect: endpoints (Zenoh locators; ``udp/HOST:PORT`` over UDP).
    zenoh_config: a json5 file applied first.
    zenoh_mode: ``peer``, or ``client`` to talk only to a ``wavebed router``
    at ``connect`` (``--router``, docs/ARCHITECTURE.md "Beyond one machine").
    key_file: the run key (None: the per-user default, wavebed.split.keyfile).
    peer_timeout: s to wait for the peers to join (and, virtual time, between
    messages). margin: real time, how long before its release tick the proxy
    forwards a packet (the playout margin, s). start_delay: real time, epoch
    = START + start_delay. status: print a status line once a second.
    merge: at its end, the process that completes its session's parts in
    ``out`` merges them (split/merge.py; ``wavebed run`` merges itself).
    figure: the merge writes figure.png.
    realtime: real time, how the node is scheduled (wavebed.split.realtime).
    out_root: no ``--out`` given: ``out`` becomes ``session_folder(out_root, session)``
    once the session is known (:mod:`wavebed.split.run_folders`).
    """

    mode: str = "virtual"
    run: str = "wavebed"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    zenoh_config: str | None = None
    zenoh_mode: str = "peer"
    clock_offset: float = 0.0  # s; test option: this side's clock runs ahead by it (§9)
    clock_drift: float = 0.0  # s/s; test option: its run-time stamps gain this much (§9)
    key_file: Path | None = None
    out: Path = Path("results")
    out_root: Path | None = None  # no --out: the node's folder is its session's under it
    peer_timeout: float = 30.0
    margin: float = 0.005
    start_delay: float = 0.5
    status: bool = True
    merge: bool = True  # the process that completes its session's parts merges them
    figure: bool = True  # the merge writes figure.png
    rerun: str = "off"  # Rerun sink: off | spawn | connect[=URL] | save[=PATH] (wavebed.recording)
    rerun_every: int = 1  # Rerun plots keep every N-th tick (--rerun-every)
    realtime: RealtimeOptions = field(default_factory=RealtimeOptions)
    transport: str = "zenoh"  # zenoh | udp (TRANSPORTS)
    # the robot's joint names as `wavebed run` resolved them: its controller and proxy
    # then resolve the scenario without loading the model (no Pinocchio: start-up)
    joint_names: tuple[str, ...] = ()


def key(run: str | int, *parts: str) -> str:
    """``wavebed/<run>/<part>/...``; an int run id is written as 16 hex digits.

    A run name or part must be one non-empty key chunk: no ``/ * $ ? #``.
    """
    run_chunk = run_hex(run) if isinstance(run, int) else run
    for chunk in (run_chunk, *parts):
        if not chunk or _FORBIDDEN & set(chunk):
            raise ValueError(f"not a key chunk: {chunk!r} (non-empty, none of '/*$?#')")
    return "/".join((KEY_ROOT, run_chunk, *parts))


def inbox(run: str, role: str) -> str:
    return key(run, role, "in")


def outbox(run: str, role: str) -> str:
    return key(run, role, "out")


def all_outboxes(run: str) -> str:
    """The key expression matching both sides' outboxes (the proxy's subscription)."""
    return outbox(run, "robot").replace("/robot/", "/*/")


def open_transport(options: NodeOptions, role: str):
    """The transport of the node of ``role`` (robot, controller or netem)."""
    if options.transport == "udp":
        from wavebed.transport.udp_nodes import open_udp

        return open_udp(role, options.listen, options.connect)
    from wavebed.transport.zenoh_transport import ZenohTransport

    return ZenohTransport(
        options.listen, options.connect, options.zenoh_config, mode=options.zenoh_mode
    )


def new_instance_id() -> int:
    """A random non-zero u64: a side process's id, or a proxy's session id."""
    return secrets.randbits(64) or 1


@dataclass
class Postman:
    """A node's sending half: every body sealed for its route, then published."""

    transport: Any
    sealer: Sealer

    @classmethod
    def of(cls, transport, key: MacKey, sender: Sender, instance: int) -> Postman:
        return cls(transport, Sealer(key, sender, instance))

    def send(self, route: str, body: bytes, kind: Kind = Kind.FRAMES, to: Any = None) -> None:
        """Seal and publish; ``to``: the source address of the message this answers
        (a UDP proxy sends there; Zenoh publishes on ``route`` whatever ``to`` is)."""
        sealed = self.sealer.seal(route, body, kind)
        send_to = getattr(self.transport, "send_to", None)
        if to is not None and send_to is not None:
            send_to(route, sealed, to)
        else:
            self.transport.publish(route, sealed)

    @property
    def room(self) -> int:
        """The largest body one message can carry, bytes."""
        return int(self.transport.max_message) - TRAILER_SIZE


LIVENESS_CHECK_S = 0.02  # real time: how often a loop checks its peers' silence
SILENCE_S = 0.45  # real time: a peer silent this long is lost if its process is gone...
STALLED_S = 2.0  # ...and, still connected (stalled, or starved by a loaded machine), this long


def transport_id(transport) -> str:
    """The transport's own peer id ("" if it has none to give)."""
    return str(getattr(transport, "peer_id", "") or "")


def peer_lost(silent: float, transport, peer: str) -> bool:
    """Real-time liveness (docs/ARCHITECTURE.md "Sessions and the wire"): a peer that sent nothing
    for ``silent`` s is lost after SILENCE_S when its transport session is gone (a killed process:
    its socket closes at once), or after STALLED_S when it is still connected or the
    transport cannot tell (UDP has no connection)."""
    if silent <= SILENCE_S:
        return False
    check = getattr(transport, "connected", None)
    if check is None:
        return silent > STALLED_S
    alive = bool(peer) and check(peer)
    return silent > STALLED_S or not alive


PHASE_LOG_ENV = "WAVEBED_PHASE_LOG"  # a file; each node appends "<wall s> <cpu s> <role> <phase>"


def mark_phase(role: str, phase: str) -> None:
    """Note that ``role`` reached ``phase`` now (wall clock, and this process's CPU
    time so far), when $WAVEBED_PHASE_LOG names a file (bench/split_speed.py times
    the start-up with it); else nothing. One ``O_APPEND`` write per line, so the
    processes of a run share the file."""
    path = os.environ.get(PHASE_LOG_ENV)
    if path:
        with open(path, "a") as log:
            log.write(f"{time.time():.6f} {time.process_time():.6f} {role} {phase}\n")


def say(message: str) -> None:
    """A status line on stderr (flushed at once, for logs and terminals)."""
    print(message, file=sys.stderr, flush=True)
