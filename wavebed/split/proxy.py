"""The netem proxy node: the only path between robot and controller.

It stamps every sample with its release tick from the direction's delay
model (``ReleaseSchedule``, DESIGN §3) and forwards it to the other side's
inbox: T1 for robot → controller, T2 for controller → robot.

- Virtual time: a batch in gives a batch out, closed by a HORIZON frame
  h = release(s_last + 1) − 1: no later frame of this direction can be
  released at or before h (release ticks are non-decreasing).
- Real time: each sample is held until ``margin`` s before its release
  tick, then forwarded alone; the receiver's buffer releases it at the tick.
"""

from __future__ import annotations

import heapq
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from netem.link import Link, link_report
from netem.packet_log import save_logs
from wavebed.core.files import atomic_write
from wavebed.core.scenario import Scenario
from wavebed.split import wire, wire_block
from wavebed.split.clock import no_gc_pauses
from wavebed.split.session import (
    ROLE_CODE,
    ROLES,
    NodeOptions,
    PeerTimeout,
    all_outboxes,
    control,
    inbox,
    provisional_session,
    say,
)
from wavebed.split.wire import Channel, Flag, Frame

SOURCE = {Channel.ROBOT_OUT: "robot", Channel.CONTROLLER_OUT: "controller"}
OTHER = {"robot": "controller", "controller": "robot"}
FORWARD_CHANNEL = {"robot": Channel.CONTROLLER_IN, "controller": Channel.ROBOT_IN}
DELAY_OF = {"robot": "T1", "controller": "T2"}  # the delay a side's output suffers
IDLE_WAIT_S = 0.05  # real time: longest wait for a packet when nothing is due


@dataclass
class Direction:
    """One direction of the link (delay and impairments) and its counters.

    The link logs what it decides for every packet (``link.log``); a watcher
    (``watch``: the Rerun recorder) is called after each stamping and reads
    the new entries of that log.
    """

    link: Link
    late_forward: int = 0
    watchers: list[Callable[[], None]] = field(default_factory=list)

    def watch(self, callback: Callable[[], None]) -> None:
        """Call ``callback()`` after every stamping."""
        self.watchers.append(callback)

    def counters(self) -> dict[str, int | None]:
        """The link's counters and the packets forwarded after their due time."""
        return {**link_report(self.link), "forwarded_after_due": self.late_forward}

    def stamp(self, frame: Frame, channel: Channel) -> list[Frame]:
        """The delivered copies of a frame, release-stamped (none if lost)."""
        releases = self.link.releases(frame.send_tick)
        self._stamped()
        return [frame.stamped(r, channel) for r in releases]

    def stamp_block(self, block: np.ndarray, channel: Channel) -> bytes:
        """The delivered copies of a block's samples, release-stamped."""
        rows: list[int] = []
        releases: list[int] = []
        for row, send in enumerate(block["send_tick"].tolist()):
            for release in self.link.releases(send):
                rows.append(row)
                releases.append(release)
        self._stamped()
        return wire_block.restamp(block[rows], np.array(releases, dtype=np.int64), channel)

    def _stamped(self) -> None:
        for callback in self.watchers:
            callback()


@dataclass
class Proxy:
    """Ports: frames from ``*/out`` in; release-stamped frames to the inboxes out."""

    scenario: Scenario
    options: NodeOptions
    directions: dict[str, Direction] = field(init=False)
    joined: set[str] = field(default_factory=set)
    ended: set[str] = field(default_factory=set)
    rejected: wire.RejectCounter = field(default_factory=wire.RejectCounter)
    epoch: float = 0.0
    scheduling: dict[str, Any] | None = None  # real time: what took effect (set by run_node)

    def __post_init__(self) -> None:
        self.directions = {
            role: Direction(Link.for_channel(self.scenario, ch)) for role, ch in DELAY_OF.items()
        }

    def serve(self, transport) -> None:
        """Join both sides, then forward until both have ended."""
        subscription = transport.subscribe(all_outboxes(self.options.run), timed_waits=True)
        self.wait_for_sides(transport, subscription)
        if self.options.mode == "realtime":
            with no_gc_pauses():
                self.forward_realtime(transport, subscription)
        else:
            self.forward_virtual(transport, subscription)

    # -- joining -------------------------------------------------------------
    def wait_for_sides(self, transport, subscription) -> None:
        deadline = time.monotonic() + self.options.peer_timeout
        while self.joined != set(ROLES):
            if time.monotonic() > deadline:
                missing = ", ".join(sorted(set(ROLES) - self.joined))
                raise PeerTimeout(
                    f"netem: {missing} did not join within {self.options.peer_timeout:g} s"
                )
            data = subscription.recv(timeout=0.1)
            if data is not None:
                self.note_hellos(transport, data)
        self.epoch = time.time() + self.options.start_delay
        for role in ROLES:
            self.send_start(transport, role)
        say(
            f"netem: robot and controller joined run '{self.options.run}', {self.options.mode} time"
        )

    def note_hellos(self, transport, data: bytes) -> None:
        for frame in wire.decode_batch(data, self.options.run_id, Channel.CONTROL, self.rejected):
            if not frame.flags & Flag.HELLO or frame.payload.size != 1:
                continue
            role = {code: r for r, code in ROLE_CODE.items()}.get(float(frame.payload[0]))
            if role is None:
                continue
            self.joined.add(role)
            present = [1.0 if r in self.joined else 0.0 for r in ROLES]
            transport.publish(
                inbox(self.options.run, role),
                control(self.options.run_id, Flag.READY, payload=present),
            )

    def send_start(self, transport, role: str) -> None:
        """START for ``role``: the epoch, and the horizon of what it will receive."""
        first_release = self.directions[OTHER[role]].link.horizon(-1) + 1
        message = control(
            self.options.run_id, Flag.START, release=first_release - 1, payload=[self.epoch]
        )
        transport.publish(inbox(self.options.run, role), message)

    # -- forwarding ----------------------------------------------------------
    def incoming_frames(self, transport, frames: list[Frame]) -> list[tuple[str, Frame]]:
        """Answer late HELLOs; return the (source role, frame) pairs to relay."""
        pairs = []
        for frame in frames:
            if frame.channel == Channel.CONTROL:
                if frame.flags & Flag.HELLO and frame.payload.size == 1:
                    role = {c: r for r, c in ROLE_CODE.items()}.get(float(frame.payload[0]))
                    if role:
                        self.send_start(transport, role)
                continue
            source = SOURCE.get(frame.channel)
            if source is None:
                self.rejected.add(wire.Reason.CHANNEL)
                continue
            pairs.append((source, frame))
        return pairs

    def forward_virtual(self, transport, subscription) -> None:
        while self.ended != set(ROLES):
            data = subscription.recv(timeout=self.options.peer_timeout)
            if data is None:
                raise PeerTimeout(f"netem: no message for {self.options.peer_timeout:g} s")
            for target, message in self.relay_message(transport, data):
                transport.publish(target, message)

    def relay_message(self, transport, data: bytes) -> list[tuple[str, bytes]]:
        """(inbox key, message) pairs for one incoming message, horizons included."""
        parts = wire_block.split_message(data, self.options.run_id)
        if parts is None or (parts[1].size and not _one_source(parts[1])):
            return self.relay_frames(transport, data)
        controls, block = parts
        out: list[tuple[str, bytes]] = []
        for source, frame in self.incoming_frames(transport, controls):
            target = inbox(self.options.run, OTHER[source])
            out += [(target, wire.encode(f)) for f in self.relay(source, frame)]
        if block.size:
            origin = SOURCE.get(Channel(int(block["channel"][0])))
            if origin is None:
                self.rejected.add(wire.Reason.CHANNEL, block.size)
                return out
            source = origin
            samples = self.directions[source].stamp_block(block, FORWARD_CHANNEL[source])
            horizon = self.horizon_frame(
                source, self.next_horizon(source, int(block["send_tick"][-1]))
            )
            message = wire.encode(horizon) + samples
            out.append((inbox(self.options.run, OTHER[source]), message))
        return out

    def relay_frames(self, transport, data: bytes) -> list[tuple[str, bytes]]:
        """The general path, frame by frame (mixed or damaged messages)."""
        frames = wire.decode_batch(data, self.options.run_id, None, self.rejected)
        batches: dict[str, list[Frame]] = {}
        last_sent: dict[str, int] = {}
        for source, frame in self.incoming_frames(transport, frames):
            batches.setdefault(source, []).extend(self.relay(source, frame))
            last_sent[source] = max(last_sent.get(source, -1), frame.send_tick)
        out = []
        for source, relayed in batches.items():
            last = last_sent[source]
            relayed.append(self.horizon_frame(source, self.next_horizon(source, last)))
            target = inbox(self.options.run, OTHER[source])
            out += [(target, m) for m in wire.encode_batches(relayed, transport.max_message)]
        return out

    def next_horizon(self, source: str, last_send: int) -> int:
        """No later frame from ``source`` is released at or before this tick."""
        return self.directions[source].link.horizon(last_send)

    def relay(self, source: str, frame: Frame) -> list[Frame]:
        """The frames for the other side: the delivered copies, or an END passed on."""
        channel = FORWARD_CHANNEL[source]
        if frame.flags & Flag.END_OF_RUN:
            self.ended.add(source)
            return [frame.stamped(frame.release_tick, channel)]
        return self.directions[source].stamp(frame, channel)

    def horizon_frame(self, source: str, horizon: int) -> Frame:
        return Frame(
            channel=FORWARD_CHANNEL[source],
            flags=Flag.HORIZON,
            run=self.options.run_id,
            seq=0,
            send_tick=-1,
            release_tick=horizon,
        )

    def forward_realtime(self, transport, subscription) -> None:
        """Hold each sample until margin s before its release tick, then forward it."""
        dt, margin = self.scenario.dt, self.options.margin
        due: list[tuple[float, int, str, bytes]] = []
        order = 0
        give_up = self.epoch + self.scenario.t_end + self.options.peer_timeout
        while self.ended != set(ROLES) or due:
            now = time.time()
            while due and due[0][0] <= now:
                _, _, target, message = heapq.heappop(due)
                transport.publish(target, message)
            # sleep until the next packet is due or one arrives: the sides need the cores
            wait = max(due[0][0] - time.time(), 1e-6) if due else IDLE_WAIT_S
            data = subscription.recv(timeout=wait)
            if data is None:
                if time.time() > give_up:
                    raise PeerTimeout("netem: the run did not end in time")
                continue
            for target, message, release in self.relay_held(transport, data):
                at = time.time() if release is None else self.epoch + release * dt - margin
                order += 1
                heapq.heappush(due, (at, order, target, message))

    def relay_held(self, transport, data: bytes) -> list[tuple[str, bytes, int | None]]:
        """Real time: (inbox, message, release tick or None to send now) per sample."""
        frames = wire.decode_batch(data, self.options.run_id, None, self.rejected)
        out: list[tuple[str, bytes, int | None]] = []
        for source, frame in self.incoming_frames(transport, frames):
            end = bool(frame.flags & Flag.END_OF_RUN)
            target = inbox(self.options.run, OTHER[source])
            for relayed in self.relay(source, frame):
                due = self.epoch + relayed.release_tick * self.scenario.dt - self.options.margin
                if not end and due < time.time():
                    self.directions[source].late_forward += 1
                out.append((target, wire.encode(relayed), None if end else relayed.release_tick))
        return out

    # -- reporting -----------------------------------------------------------
    def report(self) -> dict[str, Any]:
        report: dict[str, Any] = {
            "role": "netem",
            "run": self.options.run,
            "session": provisional_session(self.options.run_id, self.epoch) if self.epoch else None,
            "mode": self.options.mode,
            "packets_rejected": dict(self.rejected),
            "directions": {
                f"{role}->{OTHER[role]}": {
                    "delay": DELAY_OF[role],
                    **link_report(d.link),
                    "forwarded_after_due": d.late_forward,
                }
                for role, d in self.directions.items()
            },
        }
        if self.options.mode == "realtime":
            report |= {"margin_s": self.options.margin, "scheduling": self.scheduling}
        return report

    def save(self) -> dict[str, Any]:
        """``netem.json`` (the report) and ``netem.npz`` (each link's packet log)."""
        self.options.out.mkdir(parents=True, exist_ok=True)
        report = self.report()
        logs = {DELAY_OF[role]: d.link.log for role, d in self.directions.items()}
        atomic_write(self.options.out / "netem.npz", save_logs(logs))
        atomic_write(self.options.out / "netem.json", json.dumps(report, indent=2).encode())
        return report


def _one_source(block: np.ndarray) -> bool:
    return bool(np.all(block["channel"] == block["channel"][0]))
