"""One direction of the emulated link: delay (release rule) plus impairments.

The proxy node and the in-process channel both call ``releases`` for each
sample sent, so every mode loses, duplicates and reorders the same packets.
The link logs every decision (``log``, :mod:`netem.packet_log`): analysis
and Rerun read that log. Counters (sent, delivered, dropped, duplicated,
reordered) go to the summary.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from netem.delay import scenario_delay
from netem.impairments import Impairments
from netem.packet_log import LinkStats, PacketLog, stats_report
from netem.release import ReleaseSchedule
from wavebed.core.scenario import ImpairmentConfig, Scenario


@dataclass
class Link:
    """Port: ``releases(send_tick)`` → release tick of each delivered copy.

    Every call is counted (``stats``) and logged (``log``: send tick,
    undelayed release tick, release ticks of the copies)."""

    schedule: ReleaseSchedule
    impairments: Impairments
    stats: LinkStats = field(default_factory=LinkStats)
    log: PacketLog = field(default_factory=PacketLog)

    @classmethod
    def for_channel(cls, scenario: Scenario, channel: str) -> Link:
        impairment = getattr(scenario.impairments, channel)
        return cls(
            # scenario_delay refuses a delay not below t_end
            ReleaseSchedule(scenario_delay(scenario, channel), scenario.dt),
            Impairments(impairment, scenario.seed, channel, scenario.dt),
        )

    @classmethod
    def delay_only(cls, delay, dt: float) -> Link:
        """A link that only delays (no impairments)."""
        return cls(ReleaseSchedule(delay, dt), Impairments(ImpairmentConfig(), 0, "T1", dt))

    def releases(self, send_tick: int) -> list[int]:
        base = self.schedule.release_tick(send_tick)
        out = [base + extra for extra in self.impairments.fate(send_tick, send_tick)]
        self.stats.count(send_tick, out)
        self.log.record(send_tick, base, out)
        return out

    def plan(self, sends: int, start: int = 0) -> Plan:
        """What ``releases`` would return for sends start … start + sends − 1
        in order, decided up front (the release rule with numpy, then the
        seeded impairments); nothing is counted or logged until :meth:`record`.
        Windows must come in send order (the schedule and the Gilbert-Elliott
        chain carry their state)."""
        base = self.schedule.release_ticks(sends, start).tolist()
        if not self.impairments.active:
            return Plan(base, None, start)
        fates = self.impairments.fates(start, sends)  # numpy draws, fate's bits
        copies = [[b + extra for extra in f] for b, f in zip(base, fates, strict=True)]
        return Plan(base, copies, start)

    def record(self, plan: Plan, begin: int, end: int) -> None:
        """Count and log the decisions of ``plan`` for sends begin … end − 1,
        as that many ``releases`` calls would have (one copy each: at once)."""
        if end <= begin:
            return
        lo, hi = begin - plan.start, end - plan.start
        if plan.copies is not None:
            decided = zip(range(begin, end), plan.base[lo:hi], plan.copies[lo:hi], strict=True)
            for s, b, copies in decided:
                self.stats.count(s, copies)
                self.log.record(s, b, copies)
            return
        base = plan.base[lo:hi]
        st, log, delays = self.stats, self.log, np.array(base) - np.arange(begin, end)
        st.sent, st.delivered = st.sent + (end - begin), st.delivered + (end - begin)
        low, high = int(delays.min()), int(delays.max())  # release ticks never decrease
        st.min_delay_ticks = low if st.min_delay_ticks is None else min(st.min_delay_ticks, low)
        st.max_delay_ticks = high if st.max_delay_ticks is None else max(st.max_delay_ticks, high)
        st.latest_release = max(st.latest_release, base[-1])
        first = len(log.released)
        log.sent.extend(range(begin, end))
        log.undelayed.extend(base)
        log.first_copy.extend(range(first, first + end - begin))
        log.released.extend(base)

    def horizon(self, last_send: int) -> int:
        """No sample sent after ``last_send`` is released at or before this tick
        (impairments only add delay)."""
        return self.schedule.release_tick(last_send + 1) - 1


@dataclass
class Plan:
    """A link's decisions for sends start, start + 1, …: ``base[i]`` the release
    tick the delay gives send start + i, ``copies[i]`` the release ticks of its delivered copies
    (None: every send is delivered once, at ``base``: no impairments)."""

    base: list[int]
    copies: list[list[int]] | None
    start: int = 0  # the send tick of base[0]

    def releases(self, send_tick: int) -> list[int]:
        """What ``Link.releases(send_tick)`` returns."""
        i, copies = send_tick - self.start, self.copies
        return [self.base[i]] if copies is None else copies[i]


def link_report(link: Link) -> dict[str, int | None]:
    """The link's counters for a summary; ``forwarded`` = delivered copies."""
    return stats_report(link.stats)
