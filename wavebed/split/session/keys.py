"""The routes of a session: its roles, channels and Zenoh keys
(docs/ARCHITECTURE.md "Blocks and nodes").

Topology (docs/ARCHITECTURE.md "Blocks and nodes"): the robot and the controller each talk to the
netem proxy only. Each process has one inbox key and one outbox key:

    robot      publishes wavebed/<run>/robot/out,      reads wavebed/<run>/robot/in
    controller publishes wavebed/<run>/controller/out, reads wavebed/<run>/controller/in
    netem      reads wavebed/<run>/*/out, publishes both inboxes

Every message is sealed under the run key (:mod:`wavebed.split.protocol.seal`). A
session (:mod:`wavebed.split.side.join`, :mod:`wavebed.split.proxy.join`)
is one proxy, one robot and one controller with the same scenario; the
proxy's random session id is in every frame after START.
"""

from __future__ import annotations

from wavebed.core.run_id import run_hex
from wavebed.split.protocol.wire import Channel

ROLES = ("robot", "controller")
IN_CHANNEL = {"robot": Channel.ROBOT_IN, "controller": Channel.CONTROLLER_IN}
OUT_CHANNEL = {"robot": Channel.ROBOT_OUT, "controller": Channel.CONTROLLER_OUT}
KEY_ROOT = "wavebed"
_FORBIDDEN = set("/*$?#")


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
