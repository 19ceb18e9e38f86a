"""The proxy's inbox: sealed messages from the sides in; checked samples out (docs/ARCHITECTURE.md
"Sessions and the wire").

Port: ``open(data)`` → the authentic message (or None, counted), then
``frames(opened)`` → the :class:`Incoming` samples and END of a member of
this session (or None). Whatever fails a check is counted in ``rejected``
and never reaches a link: the proxy survives any message (a forged send tick
of 2**62 no longer reaches the delay model).

Checks (one frame at a time for the short messages of real time, as one
numpy block for a virtual-time batch: the same rules), in order: the seal
(``short``, ``version``, ``magic``, ``mac``, the claimed sender's outbox being
the route); the sender a member of this session (``session``) with a growing
counter (``replay``); each frame decoded with this session's id (``length``,
``session``, ``non_finite``, ...); then for a sample: the sender's channel
(``channel``) and width (``length``), no flags (``flags``), unstamped
(``release``), a send tick in [0, steps) after every one this side sent before
(``tick``: a side sends each tick once, in order); for an END: no payload
(``length``), a send tick in [last sent, steps) (``tick``); nothing after a
side's END (``tick``); on the CONTROL channel only a CLOCK request of one value
(``flags``; its latest one per side waits in ``clock_requests`` for the next
HEARTBEAT, docs/ARCHITECTURE.md "Beyond one machine"); no other control frame from a side
(``flags``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from wavebed.split.protocol import wire, wire_block
from wavebed.split.protocol.rejects import FrameRejected, Reason, RejectCounter
from wavebed.split.protocol.seal import Kind, MacKey, Opened, ReplayGuard, Sender, open_message
from wavebed.split.protocol.wire import UNSTAMPED, Channel, Flag, Frame
from wavebed.split.session import clock_offset
from wavebed.split.session.keys import OUT_CHANNEL, outbox

ROLE_OF = {Sender.ROBOT: "robot", Sender.CONTROLLER: "controller"}
BLOCK_BYTES = 1024  # a body this long is a virtual-time batch: checked as one numpy block
END_FLAGS = Flag.END_OF_RUN | Flag.DIVERGED | Flag.STOP


@dataclass
class Incoming:
    """What a member sent in one message, checked: its samples, as records (``block``,
    a virtual-time batch) or as frames (a few, real time), and its END."""

    role: str
    block: np.ndarray | None = None
    frames: list[Frame] = field(default_factory=list)
    end: Frame | None = None

    @property
    def last_send(self) -> int:
        """The send tick of the last sample (−1 if none)."""
        if self.block is not None and self.block.size:
            return int(self.block["send_tick"][-1])
        return self.frames[-1].send_tick if self.frames else -1


class ProxyInbox:
    """Ports: ``open(data)``, ``frames(opened)``; counters in ``rejected``."""

    def __init__(self, key: MacKey, run: str, widths: dict[str, int], steps: int):
        self.key, self.run, self.widths, self.steps = key, run, widths, steps
        self.rejected = RejectCounter()
        self.guard = ReplayGuard()
        self.members: dict[str, int] = {}  # role → instance (the admission's)
        self.session = 0
        self.last_send = dict.fromkeys(widths, -1)
        self.ended: set[str] = set()
        self.last_heard = dict.fromkeys(widths, time.time())
        self.clock_requests: dict[str, tuple[float, float]] = {}  # role → (t1, t2)
        self._routes = {sender: outbox(run, ROLE_OF.get(sender, "netem")) for sender in Sender}

    def open(self, data: bytes) -> Opened | None:
        """The authentic message in ``data`` (handshake or frames), or None (counted)."""
        try:
            opened = open_message(self.key, data, self._route)
        except FrameRejected as err:
            self.rejected.add(err.reason)
            return None
        if opened.sender not in ROLE_OF:
            self.rejected.add(Reason.SESSION)
            return None
        if opened.kind == Kind.FRAMES and self.members.get(ROLE_OF[opened.sender]) != (
            opened.instance
        ):
            self.rejected.add(Reason.SESSION)  # frames of a side that is not a member
            return None
        if not self.guard.fresh(opened.instance, opened.counter):
            self.rejected.add(Reason.REPLAY)
            return None
        return opened

    def _route(self, sender: Sender) -> str:
        return self._routes[sender]

    def frames(self, opened: Opened) -> Incoming | None:
        """The checked samples and END of a member's frames message."""
        role = ROLE_OF[opened.sender]
        self.last_heard[role] = time.time()
        body = opened.body
        parts = None if len(body) < BLOCK_BYTES else wire_block.split_message(body, self.session)
        if parts is not None and not parts[0]:
            block = self._checked_block(role, parts[1])
            return Incoming(role, block=block) if block.size else None
        # a few frames (real time), or not a clean block: frame by frame
        frames = wire.decode_batch(body, self.session, None, self.rejected)
        incoming = Incoming(role, frames=[f for f in frames if self._sane_sample(role, f)])
        for frame in frames:
            flagged = int(frame.flags)  # an int test: an IntFlag's truth is a Python call
            if frame.channel == Channel.CONTROL and flagged:  # unflagged: _sane_sample's
                self._clock_request(role, frame)
            elif flagged and self._sane_end(role, frame):
                incoming.end = frame
        return incoming if incoming.frames or incoming.end else None

    def _checked_block(self, role: str, block: np.ndarray) -> np.ndarray:
        """The rows of a clean block that pass every sample check (others counted)."""
        if not block.size:
            return block
        if role in self.ended:
            self.rejected.add(Reason.TICK, block.size)
            return block[:0]
        width_ok = wire_block.width_of(block) == self.widths[role]
        checks = (
            (Reason.CHANNEL, block["channel"] == OUT_CHANNEL[role]),
            (Reason.LENGTH, np.full(block.size, width_ok)),
            (Reason.FLAGS, block["flags"] == 0),
            (Reason.RELEASE, block["release_tick"] == UNSTAMPED),
            (Reason.TICK, (block["send_tick"] >= 0) & (block["send_tick"] < self.steps)),
        )
        good = np.ones(block.size, dtype=bool)
        for reason, ok in checks:
            self._count(reason, good & ~ok)
            good &= ok
        sends = np.where(good, block["send_tick"], -1)
        before = np.maximum.accumulate(np.concatenate(([self.last_send[role]], sends)))[:-1]
        self._count(Reason.TICK, good & (sends <= before))
        good &= sends > before
        block = block[good]
        if block.size:
            self.last_send[role] = int(block["send_tick"][-1])
        return block

    def _count(self, reason: Reason, bad: np.ndarray) -> None:
        if bad.any():
            self.rejected.add(reason, int(bad.sum()))

    def _sane_sample(self, role: str, frame: Frame) -> bool:
        if int(frame.flags):
            return False  # an END or a control frame: _sane_end looks at it
        reason = None
        if frame.channel != OUT_CHANNEL[role]:
            reason = Reason.CHANNEL
        elif frame.payload.size != self.widths[role]:
            reason = Reason.LENGTH
        elif frame.release_tick != UNSTAMPED:
            reason = Reason.RELEASE
        elif role in self.ended or not self.last_send[role] < frame.send_tick < self.steps:
            reason = Reason.TICK
        if reason is not None:
            self.rejected.add(reason)
            return False
        self.last_send[role] = frame.send_tick
        return True

    def _sane_end(self, role: str, frame: Frame) -> bool:
        reason = None
        if frame.channel != OUT_CHANNEL[role]:
            reason = Reason.CHANNEL
        elif frame.flags & ~END_FLAGS or not frame.flags & Flag.END_OF_RUN:
            reason = Reason.FLAGS
        elif frame.payload.size:
            reason = Reason.LENGTH
        elif role in self.ended or not self.last_send[role] <= frame.send_tick < self.steps:
            reason = Reason.TICK
        if reason is not None:
            self.rejected.add(reason)
            return False
        self.ended.add(role)
        return True

    def _clock_request(self, role: str, frame: Frame) -> None:
        receipt = clock_offset.request_receipt(frame)
        if receipt is None:
            self.rejected.add(Reason.FLAGS)
        elif role not in self.ended:
            self.clock_requests[role] = receipt
