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
from dataclasses import dataclass, field
from typing import Any

from netem.delay import make_delay
from netem.release import ReleaseSchedule
from wavebed import wire
from wavebed.config import Scenario
from wavebed.node import (
    ROLE_CODE,
    ROLES,
    NodeOptions,
    PeerTimeout,
    control,
    all_outboxes,
    inbox,
    say,
)
from wavebed.results import atomic_write
from wavebed.wire import Channel, Flag, Frame

SOURCE = {Channel.ROBOT_OUT: "robot", Channel.CONTROLLER_OUT: "controller"}
OTHER = {"robot": "controller", "controller": "robot"}
FORWARD_CHANNEL = {"robot": Channel.CONTROLLER_IN, "controller": Channel.ROBOT_IN}
DELAY_OF = {"robot": "T1", "controller": "T2"}  # the delay a side's output suffers


@dataclass
class Direction:
    """One direction of the link: its schedule and counters."""

    schedule: ReleaseSchedule
    forwarded: int = 0
    late_forward: int = 0
    min_delay_ticks: int | None = None
    max_delay_ticks: int | None = None

    def stamp(self, frame: Frame, channel: Channel) -> Frame:
        release = self.schedule.release_tick(frame.send_tick)
        ticks = release - frame.send_tick
        self.min_delay_ticks = ticks if self.min_delay_ticks is None else min(self.min_delay_ticks, ticks)
        self.max_delay_ticks = ticks if self.max_delay_ticks is None else max(self.max_delay_ticks, ticks)
        self.forwarded += 1
        return frame.stamped(release, channel)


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

    def __post_init__(self) -> None:
        dt = self.scenario.dt
        self.directions = {
            role: Direction(ReleaseSchedule(make_delay(getattr(self.scenario.delay, ch), ch), dt))
            for role, ch in DELAY_OF.items()
        }

    def serve(self, transport) -> None:
        """Join both sides, then forward until both have ended."""
        subscription = transport.subscribe(all_outboxes(self.options.run))
        self.wait_for_sides(transport, subscription)
        if self.options.mode == "realtime":
            self.forward_realtime(transport, subscription)
        else:
            self.forward_virtual(transport, subscription)

    # -- joining -------------------------------------------------------------
    def wait_for_sides(self, transport, subscription) -> None:
        deadline = time.monotonic() + self.options.peer_timeout
        while self.joined != set(ROLES):
            if time.monotonic() > deadline:
                missing = ", ".join(sorted(set(ROLES) - self.joined))
                raise PeerTimeout(f"netem: {missing} did not join within {self.options.peer_timeout:g} s")
            data = subscription.recv(timeout=0.1)
            if data is not None:
                self.note_hellos(transport, data)
        self.epoch = time.time() + self.options.start_delay
        for role in ROLES:
            self.send_start(transport, role)
        say(f"netem: robot and controller joined run '{self.options.run}', {self.options.mode} time")

    def note_hellos(self, transport, data: bytes) -> None:
        for frame in wire.decode_batch(data, self.options.run_id, Channel.CONTROL, self.rejected):
            if not frame.flags & Flag.HELLO or frame.payload.size != 1:
                continue
            role = {code: r for r, code in ROLE_CODE.items()}.get(float(frame.payload[0]))
            if role is None:
                continue
            self.joined.add(role)
            present = [1.0 if r in self.joined else 0.0 for r in ROLES]
            transport.publish(inbox(self.options.run, role), control(self.options.run_id, Flag.READY, payload=present))

    def send_start(self, transport, role: str) -> None:
        """START for ``role``: the epoch, and the horizon of what it will receive."""
        first_release = self.directions[OTHER[role]].schedule.release_tick(0)
        message = control(self.options.run_id, Flag.START, release=first_release - 1, payload=[self.epoch])
        transport.publish(inbox(self.options.run, role), message)

    # -- forwarding ----------------------------------------------------------
    def incoming(self, transport, data: bytes) -> list[tuple[str, Frame]]:
        """Decode a message; answer late HELLOs; return (source role, frame) pairs."""
        pairs = []
        for frame in wire.decode_batch(data, self.options.run_id, None, self.rejected):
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
            batches: dict[str, list[Frame]] = {}
            for source, frame in self.incoming(transport, data):
                batches.setdefault(source, []).append(self.relay(source, frame))
            for source, frames in batches.items():
                last = max(f.send_tick for f in frames)
                horizon = self.directions[source].schedule.release_tick(last + 1) - 1
                frames.append(self.horizon_frame(source, horizon))
                target = inbox(self.options.run, OTHER[source])
                for message in wire.encode_batches(frames, transport.max_message):
                    transport.publish(target, message)

    def relay(self, source: str, frame: Frame) -> Frame:
        """The frame for the other side: stamped, or an END passed on."""
        channel = FORWARD_CHANNEL[source]
        if frame.flags & Flag.END_OF_RUN:
            self.ended.add(source)
            return frame.stamped(frame.release_tick, channel)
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
                transport.publish(inbox(self.options.run, target), message)
            wait = min(due[0][0] - now, 1e-3) if due else 1e-3
            data = subscription.recv(timeout=max(wait, 0.0))
            if data is None:
                if time.time() > give_up:
                    raise PeerTimeout("netem: the run did not end in time")
                continue
            for source, frame in self.incoming(transport, data):
                out = self.relay(source, frame)
                at = self.epoch + out.release_tick * dt - margin
                if frame.flags & Flag.END_OF_RUN:
                    at = time.time()
                elif at < time.time():
                    self.directions[source].late_forward += 1
                order += 1
                heapq.heappush(due, (at, order, OTHER[source], wire.encode(out)))

    # -- reporting -----------------------------------------------------------
    def report(self) -> dict[str, Any]:
        return {
            "role": "netem",
            "run": self.options.run,
            "mode": self.options.mode,
            "packets_rejected": dict(self.rejected),
            "directions": {
                f"{role}->{OTHER[role]}": {
                    "delay": DELAY_OF[role],
                    "forwarded": d.forwarded,
                    "forwarded_after_due": d.late_forward,
                    "min_delay_ticks": d.min_delay_ticks,
                    "max_delay_ticks": d.max_delay_ticks,
                }
                for role, d in self.directions.items()
            },
        }

    def save(self) -> dict[str, Any]:
        self.options.out.mkdir(parents=True, exist_ok=True)
        report = self.report()
        atomic_write(self.options.out / "netem.json", json.dumps(report, indent=2).encode())
        return report
