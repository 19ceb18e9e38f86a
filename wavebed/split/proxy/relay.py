"""The proxy's two forwarding loops: virtual time and real time (docs/ARCHITECTURE.md "The three
modes").

Both take the checked samples of a member (:mod:`wavebed.split.proxy.inbox`),
stamp them with their release ticks (the direction's link, T1 for robot →
controller, T2 for controller → robot) and send them to the other side.

- Virtual time: a batch in gives a batch out, each message led by a HORIZON
  h = release(s + 1) − 1 for its last send tick s (no later frame of this
  direction is released at or before h; release ticks are non-decreasing),
  clamped to the run's last tick. A batch too large for one message (more
  copies than samples: duplicates) is cut only between send ticks, each piece
  with its own horizon. No message from a member for ``--peer-timeout`` s
  ends the session (``peer lost``), nor for 0.45 s from one whose process is
  gone (Zenoh: its session closed; :func:`_check_gone`).
- Real time: each sample is held until ``margin`` s before its release tick,
  then forwarded alone; the receiver's buffer releases it at the tick. The
  proxy wakes once a tick (WAKE_PHASE into it), takes what has arrived and
  forwards what falls due before its next wake, up to a tick early (one wake
  a tick instead of one per packet and per due time: docs/decisions/0004-margin-rule.md). The
  proxy sends each member a HEARTBEAT every HEARTBEAT_S (0.05 s, so a side
  hears from it at least every 100 ms even when the link drops everything),
  and a member silent since the epoch for longer than the liveness rule allows
  (:func:`wavebed.split.session.liveness.peer_lost`, checked every 20 ms as the sides
  check it: 0.45 s once its process is gone, 2 s if it is only stalled) is
  lost: the other side gets ABORTED + PEER_LOST and ends at once.
"""

from __future__ import annotations

import heapq
import math
import time
from typing import Protocol

import numpy as np

from wavebed.core.run import EndedBy
from wavebed.core.scenario import Scenario
from wavebed.core.stops import check_stop, stops_raise
from wavebed.split.protocol import wire, wire_block
from wavebed.split.protocol.wire import Channel, Flag, Frame
from wavebed.split.proxy.direction import Direction
from wavebed.split.proxy.inbox import Incoming, ProxyInbox
from wavebed.split.proxy.join import Admission
from wavebed.split.realtime.clock import TickClock
from wavebed.split.realtime.scheduling import loop_scheduling
from wavebed.split.session.console import say
from wavebed.split.session.keys import ROLES, inbox
from wavebed.split.session.liveness import LIVENESS_CHECK_S, SILENCE_S, PeerTimeout, peer_lost
from wavebed.split.session.options import NodeOptions
from wavebed.split.session.postman import Postman

OTHER = {"robot": "controller", "controller": "robot"}
FORWARD_CHANNEL = {"robot": Channel.CONTROLLER_IN, "controller": Channel.ROBOT_IN}
HEARTBEAT_S = 0.05  # real time: a HEARTBEAT to each member this often
GONE_CHECK_S = 0.1  # virtual time: how often a wait looks for a member whose process is gone
WAKE_PHASE = 0.5  # real time: the proxy wakes this far (ticks) into each tick, after the sides send


class RelayedProxy(Protocol):
    """What the forwarding loops use of the proxy (:class:`wavebed.split.proxy.node.Proxy`):
    its session, links (``directions``), admission, inbox and sending half; ``lost`` and
    ``ended_by`` they set (a member lost)."""

    scenario: Scenario
    options: NodeOptions
    session: int
    epoch: float  # wall s of tick 0
    directions: dict[str, Direction]
    admission: Admission
    inbox: ProxyInbox
    postman: Postman | None
    lost: list[str]
    ended_by: EndedBy

    def take(self, data: bytes) -> Incoming | None: ...
    def tell_members(self, flags: Flag, skip: set[str] | frozenset[str] = frozenset()) -> None: ...


def _postman(proxy: RelayedProxy) -> Postman:
    """The proxy's sending half (the proxy's ``serve`` sets it before the loops)."""
    assert proxy.postman is not None
    return proxy.postman


def forward_virtual(proxy: RelayedProxy, subscription) -> None:
    """Relay batches with their horizons until both sides have ended."""
    timeout, heard = proxy.options.peer_timeout, proxy.inbox.last_heard
    postman = _postman(proxy)
    for role in heard:
        heard[role] = time.time()
    while proxy.inbox.ended != set(ROLES):
        left = max(heard.values()) + timeout - time.time()
        if left <= 0:
            raise PeerTimeout(f"no message from the sides for {timeout:g} s")
        with stops_raise():  # a stop ends the wait at once
            data = subscription.recv(timeout=min(left, GONE_CHECK_S))
        if data is None:
            _check_gone(proxy)
        incoming = None if data is None else proxy.take(data)
        if incoming is not None:
            for target, body in virtual_messages(proxy, incoming):
                postman.send(target, body)


def _check_gone(proxy: RelayedProxy) -> None:
    """Virtual time: a member silent for SILENCE_S whose process is gone (its Zenoh
    session closed: killed) ends the session at once (PeerTimeout), not after
    ``--peer-timeout``; a silent member still connected may just be slow (a
    costly tick), and UDP cannot tell: those get the timeout."""
    connected = getattr(_postman(proxy).transport, "connected", None)
    if connected is None:
        return
    now = time.time()
    for role in ROLES:
        zid = proxy.admission.zids.get(role, "")
        silent = now - proxy.inbox.last_heard[role]
        if role not in proxy.inbox.ended and zid and silent > SILENCE_S and not connected(zid):
            proxy.lost.append(role)
            raise PeerTimeout(f"the {role}'s process is gone (silent {silent:.2f} s)")


def virtual_messages(proxy: RelayedProxy, incoming: Incoming) -> list[tuple[str, bytes]]:
    """(inbox key, body) of the stamped samples, horizons in front, then an END."""
    role, block = incoming.role, incoming.block
    if block is None:  # the few frames of a damaged batch: as records
        block = wire_block.block_of(incoming.frames, proxy.inbox.widths[role])
    target = inbox(proxy.options.run, OTHER[role])
    out: list[tuple[str, bytes]] = []
    if block.size:
        stamped = _stamped(proxy, role, block)
        rows = max(1, (_postman(proxy).room - wire.HEADER_SIZE) // block.dtype.itemsize)
        pieces = wire_block.send_tick_chunks(stamped, rows)
        last = incoming.last_send
        for i, piece in enumerate(pieces):
            upto = last if i == len(pieces) - 1 else int(piece["send_tick"][-1])
            out.append((target, _horizon(proxy, role, upto) + piece.tobytes()))
        if not pieces:  # every copy lost: the horizon still moves on
            out.append((target, _horizon(proxy, role, last)))
    if incoming.end is not None:
        out.append((target, _passed_on(incoming.end, role)))
    return out


class RealtimeForwarder:
    """Real time: hold each sample until margin s before its release, then forward it."""

    def __init__(self, proxy: RelayedProxy):
        self.proxy = proxy
        self.due: list[tuple[float, int, str, bytes, Direction | None]] = []
        self.order = 0
        self.lost: set[str] = set()
        self.wakes = 0
        self.targets = {role: inbox(proxy.options.run, OTHER[role]) for role in ROLES}
        self.loop_cpu_s: float | None = None  # the loop thread's CPU time, once it ends
        self.checked_at = math.inf  # wall s of the last look at the members' silence

    def run(self, subscription) -> None:
        """Wake once a tick, half a tick after its start: take what has arrived,
        forward what falls due before the next wake (up to one tick early: the
        receiver's buffer holds it to its release tick either way)."""
        proxy = self.proxy
        dt = proxy.scenario.dt
        for role in ROLES:
            proxy.inbox.last_heard[role] = proxy.epoch  # silence counts from tick 0
        clock = TickClock(proxy.epoch + WAKE_PHASE * dt, dt, spin=0.0)
        loop_scheduling(proxy.options.realtime, raise_by=0)
        wake = max(0, math.ceil(clock.now_tick()))
        cpu_began = time.thread_time()
        try:
            self._wake_loop(subscription, clock, wake)
        finally:
            self.loop_cpu_s = time.thread_time() - cpu_began

    def _wake_loop(self, subscription, clock: TickClock, wake: int) -> None:
        """The wakes of :meth:`run`, until both members have ended or been lost
        and nothing is held."""
        proxy, dt = self.proxy, self.proxy.scenario.dt
        give_up = proxy.epoch + proxy.scenario.t_end + proxy.options.peer_timeout
        next_beat = time.time()
        check_every = max(1, round(LIVENESS_CHECK_S / dt))
        # what is held keeps it going only while the session is whole (a lost member's
        # session is over: its peer was told to end, nothing held reaches a use)
        while (proxy.inbox.ended | self.lost) != set(ROLES) or (self.due and not self.lost):
            check_stop()  # between wakes (a wait is at most a tick)
            self.wakes += 1
            clock.wait(wake)
            self._take_arrived(subscription)
            now = time.time()
            self._forward_due(now, before=now + dt)
            if now >= next_beat:
                proxy.tell_members(Flag.HEARTBEAT, skip=self.lost)
                next_beat = now + HEARTBEAT_S
            if self.wakes % check_every == 0:  # as the sides: silence every 20 ms
                self._check_members(now)
                if now > give_up:
                    raise PeerTimeout("the run did not end in time")
            wake = max(wake + 1, math.floor(clock.now_tick()) + 1)  # a stall skips ticks

    def _take_arrived(self, subscription) -> None:
        """Every message that has arrived since the last wake, checked and held."""
        proxy = self.proxy
        while (data := subscription.try_recv()) is not None:
            incoming = proxy.take(data)
            if incoming is not None:
                self._hold(incoming)

    def _forward_due(self, now: float, before: float) -> None:
        """Send every held message due before ``before`` (wall s); a sample's
        direction counts its lateness (negative: sent early)."""
        send = _postman(self.proxy).send
        while self.due and self.due[0][0] < before:
            at, _, target, body, direction = heapq.heappop(self.due)
            send(target, body)
            if direction is not None:
                direction.forwarded(now - at)

    def _hold(self, incoming: Incoming) -> None:
        proxy, role = self.proxy, incoming.role
        target = self.targets[role]
        dt, margin, now = proxy.scenario.dt, proxy.options.margin, time.time()
        direction, channel = proxy.directions[role], FORWARD_CHANNEL[role]
        copies: list[tuple[int, bytes]] = [
            (release, wire.encode_stamped(frame, release, channel))
            for frame in incoming.frames
            for release in direction.releases(frame.send_tick)
        ]
        if incoming.block is not None and incoming.block.size:
            stamped = _stamped(proxy, role, incoming.block)
            copies += zip(
                stamped["release_tick"].tolist(), [r.tobytes() for r in stamped], strict=True
            )
        for release, body in copies:
            self._push(proxy.epoch + release * dt - margin, target, body, direction)
        if incoming.end is not None:
            self._push(now, target, _passed_on(incoming.end, role))

    def _push(
        self, at: float, target: str, body: bytes, direction: Direction | None = None
    ) -> None:
        """Hold ``body`` until ``at`` (wall s); a sample's ``direction`` counts its lateness."""
        self.order += 1
        heapq.heappush(self.due, (at, self.order, target, body, direction))

    def _check_members(self, now: float) -> None:
        """A member that went silent is lost (session.peer_lost): the other one is told.
        After a stall of the proxy itself (SIGSTOP, a starved machine) the silence
        was its own: each member's counts afresh, so what it sent meanwhile is read."""
        proxy = self.proxy
        if now - self.checked_at > SILENCE_S:
            for role in ROLES:
                proxy.inbox.last_heard[role] = max(proxy.inbox.last_heard[role], now)
        self.checked_at = now
        for role in ROLES:
            if role in proxy.inbox.ended or role in self.lost:
                continue
            silent = now - proxy.inbox.last_heard[role]
            zid = proxy.admission.zids.get(role, "")
            if peer_lost(silent, _postman(proxy).transport, zid):
                self.lost.add(role)
                proxy.lost.append(role)
                proxy.ended_by = EndedBy.PEER_LOST
                say(f"netem: no message from the {role} for {silent:.2f} s: the session ends")
                # the lost one too: a stalled member that resumes ends at once
                proxy.tell_members(Flag.ABORTED | Flag.PEER_LOST)


def _stamped(proxy: RelayedProxy, role: str, block: np.ndarray) -> np.ndarray:
    """The delivered copies of the block's samples, release-stamped, as records."""
    data = proxy.directions[role].stamp_block(block, FORWARD_CHANNEL[role])
    return np.frombuffer(data, block.dtype)


def _horizon(proxy: RelayedProxy, role: str, last_send: int) -> bytes:
    """A HORIZON for the receiver of ``role``'s samples, after send tick ``last_send``."""
    horizon = min(proxy.directions[role].link.horizon(last_send), proxy.scenario.steps - 1)
    frame = Frame(
        channel=FORWARD_CHANNEL[role],
        flags=Flag.HORIZON,
        session=proxy.session,
        seq=0,
        send_tick=-1,
        release_tick=horizon,
    )
    return wire.encode(frame)


def _passed_on(end: Frame, role: str) -> bytes:
    """A side's END, on its way to the other side."""
    return wire.encode(end.stamped(end.release_tick, FORWARD_CHANNEL[role]))
