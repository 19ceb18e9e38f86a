"""Sealed messages: every message on the wire carries a MAC under the run key (docs/ARCHITECTURE.md
"Sessions and the wire").

A message is a body (frames, :mod:`wavebed.split.protocol.wire`, or a handshake,
:mod:`wavebed.split.protocol.handshake`) followed by a 40-byte trailer, little-endian:

| offset from the end | size | field    | type | meaning                                     |
|--------------------:|-----:|----------|------|---------------------------------------------|
|                 −40 |    2 | magic    | 2s   | ``b"WS"``                                   |
|                 −38 |    1 | version  | u8   | :data:`.wire.VERSION`                       |
|                 −37 |    1 | sender   | u8   | :class:`Sender`                             |
|                 −36 |    1 | kind     | u8   | :class:`Kind` of the body                   |
|                 −35 |    3 | reserved |      | zero                                        |
|                 −32 |    8 | instance | u64  | the sender process: a side's random id; the |
|                     |      |          |      | proxy's session id                          |
|                 −24 |    8 | counter  | u64  | per sender, +1 per message (replay guard)   |
|                 −16 |   16 | tag      | 16s  | keyed BLAKE2b-128 of route ‖ 0 ‖ the rest   |

The tag covers the *route* (the key expression the message is meant for,
``wavebed/<run>/<role>/in|out``, so a message cannot be moved to another run
or inbox), the body and the first 24 bytes of the trailer. The key is the run
key (:mod:`wavebed.split.protocol.keyfile`), shared by the three processes of a run.

One MAC per message, not per frame: a real-time message holds one frame, a
virtual-time message up to 340 (32 KiB). Measured on the 2-core VM
(bench/seal_cost.py: keyed BLAKE2b, the keyed prototype copied per message):
seal + open ~3 µs for a one-frame message (the tag itself ~0.6 µs), ~80 µs
for a 340-frame batch, i.e. ~0.25 µs per frame, where a MAC per frame would
cost at least the ~0.6 µs of a tag per frame, plus the framing.

What it protects: integrity and authenticity (only a holder of the key can
make a message the receivers accept; a changed byte, a message of another run
or for another inbox, and, with :class:`ReplayGuard`, a message sent again
are refused). Not secrecy: the payloads travel in clear; Zenoh's TLS (as in
the Docker setup) hides them.

Opening checks, in this order, and raises FrameRejected with the first failing
reason: ``short`` (fewer bytes than a trailer), ``version`` (a frame or
trailer of another wire version), ``magic``, ``mac``.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import struct
from collections import OrderedDict
from collections.abc import Callable
from typing import NamedTuple

from wavebed.split.protocol.rejects import FrameRejected, Reason
from wavebed.split.protocol.wire import MAGIC as FRAME_MAGIC
from wavebed.split.protocol.wire import VERSION

MAGIC = b"WS"
TRAILER = struct.Struct("<2sBBB3xQQ16s")
TRAILER_SIZE = TRAILER.size  # 40 bytes
TAG_SIZE = 16
_PERSON = b"wavebed-wire-v2"  # BLAKE2b personalisation: this use of the key only
_MAX_KEY = 64  # BLAKE2b's longest key, bytes


class Sender(enum.IntEnum):
    """Who sealed a message (trailer offset −37)."""

    ROBOT = 1
    CONTROLLER = 2
    NETEM = 3


SENDER_OF_ROLE = {"robot": Sender.ROBOT, "controller": Sender.CONTROLLER, "netem": Sender.NETEM}


class Kind(enum.IntEnum):
    """What the body of a message is (trailer offset −36)."""

    FRAMES = 1
    HANDSHAKE = 2


class MacKey:
    """The run key, ready to tag: ``tag(route, data)`` → 16 bytes."""

    def __init__(self, key: bytes):
        if len(key) < 16:
            raise ValueError("a run key has at least 16 bytes")
        if len(key) > _MAX_KEY:
            key = hashlib.blake2b(key, digest_size=_MAX_KEY).digest()
        self._prototype = hashlib.blake2b(key=key, digest_size=TAG_SIZE, person=_PERSON)

    def tag(self, route: str, data: bytes | memoryview) -> bytes:
        mac = self._prototype.copy()
        mac.update(route.encode())
        mac.update(b"\0")
        mac.update(data)
        return mac.digest()


class Sealer:
    """Port: ``seal(route, body, kind)`` → the message bytes, counter +1 each."""

    def __init__(self, key: MacKey, sender: Sender, instance: int):
        self.key, self.sender, self.instance = key, sender, instance
        self.counter = 0

    def seal(self, route: str, body: bytes, kind: Kind = Kind.FRAMES) -> bytes:
        self.counter += 1
        head = TRAILER.pack(MAGIC, VERSION, self.sender, kind, self.instance, self.counter, b"")
        unsigned = body + head[:-TAG_SIZE]
        return unsigned + self.key.tag(route, unsigned)


class Opened(NamedTuple):
    """An authentic message: who sent it, its counter, and the body (a named
    tuple: made once per message, ~0.2 µs against a frozen dataclass's ~0.6)."""

    sender: Sender
    kind: Kind
    instance: int
    counter: int
    body: bytes


def open_message(key: MacKey, data: bytes, route_of: Callable[[Sender], str]) -> Opened:
    """The authentic message in ``data``, or FrameRejected (module doc for the checks).

    ``route_of(sender)``: the key expression a message of that sender is meant
    for here (a side: its inbox, whoever claims to send; the proxy: the
    claimed sender's outbox).
    """
    if len(data) >= 3 and data[:2] == FRAME_MAGIC and data[2] != VERSION:
        raise FrameRejected(Reason.VERSION, f"a version {data[2]} frame, not {VERSION}")
    if len(data) < TRAILER_SIZE:
        raise FrameRejected(Reason.SHORT, f"{len(data)} < {TRAILER_SIZE} bytes")
    magic, version, sender, kind, instance, counter, tag = TRAILER.unpack_from(
        data, len(data) - TRAILER_SIZE
    )
    if magic != MAGIC:
        raise FrameRejected(Reason.MAGIC, "no trailer (unsealed message)")
    if version != VERSION:
        raise FrameRejected(Reason.VERSION, f"{version} != {VERSION}")
    if sender not in _SENDERS or kind not in _KINDS:
        raise FrameRejected(Reason.MAC, f"sender {sender}, kind {kind}")
    view = memoryview(data)
    expected = key.tag(route_of(_SENDERS[sender]), view[:-TAG_SIZE])
    if not hmac.compare_digest(expected, tag):
        raise FrameRejected(Reason.MAC, "the tag does not verify under the run key")
    body = bytes(view[: len(data) - TRAILER_SIZE])
    return Opened(_SENDERS[sender], _KINDS[kind], instance, counter, body)


_SENDERS = {s.value: s for s in Sender}
_KINDS = {k.value: k for k in Kind}


class ReplayGuard:
    """Counters seen per sender instance: each must exceed the last one accepted.

    Zenoh delivers one publisher's messages in order, so a counter that does
    not grow is a message sent again. Remembers the newest ``capacity``
    instances (the members of a session, and a few that tried to join).
    """

    def __init__(self, capacity: int = 64):
        self.capacity = capacity
        self._last: OrderedDict[int, int] = OrderedDict()

    def fresh(self, instance: int, counter: int) -> bool:
        """True, and remembered, if ``counter`` is new for ``instance``."""
        last = self._last.get(instance, 0)
        if counter <= last:
            return False
        self._last[instance] = counter
        self._last.move_to_end(instance)
        while len(self._last) > self.capacity:
            self._last.popitem(last=False)
        return True
