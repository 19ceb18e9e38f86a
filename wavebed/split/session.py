"""What every node shares: options, keys, the join handshake, shutdown.

Topology (DESIGN §4): the robot and the controller each talk to the netem
proxy only. Each process has one inbox key and one outbox key:

    robot      publishes wavebed/<run>/robot/out,      reads wavebed/<run>/robot/in
    controller publishes wavebed/<run>/controller/out, reads wavebed/<run>/controller/in
    netem      reads wavebed/<run>/*/out, publishes both inboxes

Join: a side sends HELLO on its outbox every 0.25 s until the proxy answers
START (carrying the real-time epoch, and in virtual time the side's first
horizon). The proxy answers every HELLO with READY saying who has joined,
so a waiting side can say whom it waits for.
"""

from __future__ import annotations

import hashlib
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wavebed.core.run import run_hex, run_id_from_name
from wavebed.split import wire
from wavebed.split.realtime import RealtimeOptions
from wavebed.split.wire import Channel, Flag, Frame

ROLES = ("robot", "controller")
ROLE_CODE = {"robot": 1.0, "controller": 2.0}
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
HELLO_PERIOD_S = 0.25
KEY_ROOT = "wavebed"
_FORBIDDEN = set("/*$?#")
IN_CHANNEL = {"robot": Channel.ROBOT_IN, "controller": Channel.CONTROLLER_IN}
OUT_CHANNEL = {"robot": Channel.ROBOT_OUT, "controller": Channel.CONTROLLER_OUT}


class PeerTimeout(RuntimeError):
    """A peer did not join, or stopped answering, within the timeout."""


@dataclass(frozen=True)
class NodeOptions:
    """How a node runs; built once from the command line.

    mode: ``virtual`` (deterministic, as fast as possible) or ``realtime``.
    run: the run name; keys, run id and recording id derive from it.
    listen / connect: Zenoh endpoints. zenoh_config: a json5 file applied first.
    peer_timeout: s to wait for the peers to join (and, virtual time, between
    messages). margin: real time, how long before its release tick the proxy
    forwards a packet (the playout margin, s). start_delay: real time, epoch
    = START + start_delay. status: print a status line once a second.
    merge: at its end, the process that completes its session's parts in
    ``out`` merges them (split/merge.py; ``wavebed run`` merges itself).
    figure: the merge writes figure.png.
    realtime: real time, how the node is scheduled (wavebed.split.realtime).
    """

    mode: str = "virtual"
    run: str = "wavebed"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    zenoh_config: str | None = None
    out: Path = Path("results")
    peer_timeout: float = 30.0
    margin: float = 0.005
    start_delay: float = 0.5
    status: bool = True
    merge: bool = True  # the process that completes its session's parts merges them
    figure: bool = True  # the merge writes figure.png
    rerun: str = "off"  # Rerun sink: off | spawn | connect[=URL] | save[=PATH] (wavebed.recording)
    realtime: RealtimeOptions = field(default_factory=RealtimeOptions)

    @property
    def run_id(self) -> int:
        return run_id_from_name(self.run)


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


def open_transport(options: NodeOptions):
    """The Zenoh transport of a node."""
    from wavebed.transport.zenoh_transport import ZenohTransport

    return ZenohTransport(options.listen, options.connect, options.zenoh_config)


def control(run_id: int, flags: Flag, tick: int = 0, release: int = -1, payload=()) -> bytes:
    """One encoded CONTROL frame."""
    frame = Frame(
        channel=Channel.CONTROL,
        flags=flags,
        run=run_id,
        seq=0,
        send_tick=tick,
        release_tick=release,
        payload=np.asarray(payload, dtype=float),
    )
    return wire.encode(frame)


@dataclass
class Start:
    """What the proxy's START says: the wall-clock epoch and the first horizon."""

    epoch: float
    horizon: int


def provisional_session(run_id: int, epoch: float) -> str:
    """A session id, 16 hex digits, until START carries a random one (issue #11).

    Only the three processes of one session share START's epoch; every
    report (``<role>.json``, ``netem.json``) names its session with it.
    """
    digest = hashlib.blake2b(f"{run_id}:{epoch!r}".encode(), digest_size=8)
    return digest.hexdigest()


@dataclass
class JoinState:
    waiting_for: set[str] = field(default_factory=set)


def join(transport, subscription, role: str, options: NodeOptions, log=print) -> Start:
    """Say HELLO until START arrives; PeerTimeout after ``peer_timeout`` s."""
    deadline = time.monotonic() + options.peer_timeout
    hello = control(options.run_id, Flag.HELLO, payload=[ROLE_CODE[role]])
    state = JoinState()
    said = ""
    while time.monotonic() < deadline:
        transport.publish(outbox(options.run, role), hello)
        next_hello = time.monotonic() + HELLO_PERIOD_S
        while (left := next_hello - time.monotonic()) > 0:
            data = subscription.recv(timeout=left)
            if data is None:
                break
            start = _read_join_reply(data, options.run_id, state)
            if start is not None:
                return start
        waiting = ", ".join(sorted(state.waiting_for)) or "the netem proxy"
        if waiting != said:
            log(f"{role}: waiting for {waiting} to join run '{options.run}'")
            said = waiting
    who = ", ".join(sorted(state.waiting_for)) or f"the netem proxy (at {options.connect})"
    raise PeerTimeout(
        f"{role}: {who} did not join run '{options.run}' within {options.peer_timeout:g} s"
    )


def _read_join_reply(data: bytes, run_id: int, state: JoinState) -> Start | None:
    for frame in wire.decode_batch(data, run_id):
        if frame.channel != Channel.CONTROL:
            continue
        if frame.flags & Flag.START:
            return Start(epoch=float(frame.payload[0]), horizon=frame.release_tick)
        if frame.flags & Flag.READY:
            present = dict(zip(ROLES, frame.payload, strict=False))
            state.waiting_for = {r for r, here in present.items() if not here}
    return None


class Stop(Exception):
    """Raised by SIGTERM (SIGINT raises KeyboardInterrupt) to end a node cleanly."""


def install_stop_handlers() -> None:
    """Make SIGTERM end the node like Ctrl-C: results written, transport closed."""

    def _raise(signum, frame):
        raise Stop(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, _raise)


def say(message: str) -> None:
    """A status line on stderr (flushed at once, for logs and terminals)."""
    print(message, file=sys.stderr, flush=True)
