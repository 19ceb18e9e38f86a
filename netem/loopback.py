"""The in-process channel (LoopbackChannel): the proxy's link (release rule and impairments)
plus the receiver's playout buffer.

The split-process proxy runs the same ``Link`` and the receiving node keeps
a ``PlayoutBuffer``; in one process both halves sit here, so every mode
shares the same mechanisms and the same seeded impairments.
"""

from __future__ import annotations

import numpy as np

from netem.link import Link, Plan
from wavebed.core.playout import PlayoutBuffer
from wavebed.core.ports import Sample

PLAN_WINDOW = 65536  # sends decided at once: fast, and the plan's memory stays bounded


class LoopbackChannel:
    """Ports: send(tick, payload); the receiver takes its Sample with ``receive(tick)``.

    With ``sends`` (the run's ticks), the link's decisions are made up front,
    PLAN_WINDOW sends at a time (:meth:`netem.link.Link.plan`: the schedule is
    a pure function of the scenario, seed and send tick), and a send is a
    look-up; :meth:`settle` counts and logs the sends made so far, so the
    link's log and counters are those of the per-tick path. Sends must then
    come in order from tick 0, as the in-process loop makes them.
    """

    def __init__(
        self,
        link: Link,
        width: int,
        wave_width: int = 0,
        sends: int | None = None,
        window: int = PLAN_WINDOW,
    ):
        self.link, self.window = link, window
        self.buffer = PlayoutBuffer(width, wave_width)
        self.sends = sends
        self.plan: Plan | None = self._plan(0) if sends else None
        self.sent = 0  # sends made (the next send tick, planned)
        self.recorded = 0  # sends counted and logged in the link

    def _plan(self, start: int) -> Plan:
        assert self.sends is not None
        return self.link.plan(min(self.window, max(self.sends - start, 1)), start)

    def send(self, tick: int, payload: np.ndarray) -> None:
        """Hand ``payload`` over: the sender must not change it afterwards
        (the blocks return a fresh array every tick)."""
        plan, push = self.plan, self.buffer.push
        if plan is None:
            for release in self.link.releases(tick):
                push(release, tick, payload)
            return
        i = tick - plan.start
        if i >= len(plan.base):  # the next window
            self.settle()
            plan = self.plan = self._plan(tick)
            i = 0
        self.sent = tick + 1
        if plan.copies is None:  # one copy each: no list per send
            push(plan.base[i], tick, payload)
            return
        for release in plan.copies[i]:
            push(release, tick, payload)

    def planned(self, first: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """The planned release ticks of sends first … (at most) stop − 1, the next
        window's when the current one has ended, as int64 (offsets, releases): send
        first + i's copies are ``releases[offsets[i]:offsets[i + 1]]``; ``len(offsets)
        − 1`` sends, fewer than asked at the window's end. Nothing counts as sent
        until :meth:`made` (the compiled tick, wavebed/native/loop.py)."""
        plan = self.plan
        if plan is None or first != self.sent:
            raise ValueError(f"planned sends from {first}: the channel is at {self.sent}")
        if first - plan.start >= len(plan.base):
            self.settle()
            plan = self.plan = self._plan(first)
        lo, hi = first - plan.start, min(stop - plan.start, len(plan.base))
        if plan.copies is None:
            return np.arange(hi - lo + 1, dtype=np.int64), np.array(plan.base[lo:hi], np.int64)
        copies = plan.copies[lo:hi]
        offsets = np.zeros(hi - lo + 1, dtype=np.int64)
        np.cumsum([len(c) for c in copies], out=offsets[1:])
        releases = np.fromiter((r for c in copies for r in c), np.int64, int(offsets[-1]))
        return offsets, releases

    def made(self, stop: int) -> None:
        """The planned sends up to stop − 1 were made (by the compiled tick)."""
        self.sent = stop

    def settle(self) -> None:
        """Count and log in the link the planned sends made since the last settle."""
        if self.plan is not None:
            self.link.record(self.plan, self.recorded, self.sent)
            self.recorded = self.sent

    def receive(self, tick: int) -> Sample:
        """The receiver's Sample in use at ``tick`` (its playout buffer)."""
        return self.buffer.take(tick)
