"""One direction of the emulated link: delay (release rule) plus impairments.

The proxy node and the in-process channel both call ``releases`` for each
sample sent, so every mode loses, duplicates and reorders the same packets.
Counters (sent, delivered, dropped, duplicated, reordered) go to the summary.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from netem.delay import scenario_delay
from netem.impairments import Impairments
from netem.release import ReleaseSchedule
from wavebed.core.scenario import ImpairmentConfig, Scenario


@dataclass
class LinkStats:
    sent: int = 0
    delivered: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    min_delay_ticks: int | None = None
    max_delay_ticks: int | None = None


@dataclass
class Link:
    """Port: ``releases(send_tick)`` → release tick of each delivered copy."""

    schedule: ReleaseSchedule
    impairments: Impairments
    stats: LinkStats = field(default_factory=LinkStats)
    _latest_release: int = -1

    @classmethod
    def for_channel(cls, scenario: Scenario, channel: str) -> Link:
        delay = scenario_delay(scenario, channel)  # refuses a delay not below t_end
        impairment = getattr(scenario.impairments, channel)
        return cls(
            ReleaseSchedule(delay, scenario.dt),
            Impairments(impairment, scenario.seed, channel, scenario.dt),
        )

    @classmethod
    def delay_only(cls, delay, dt: float) -> Link:
        """A link that only delays (no impairments)."""
        return cls(ReleaseSchedule(delay, dt), Impairments(ImpairmentConfig(), 0, "T1", dt))

    def releases(self, send_tick: int) -> list[int]:
        base = self.schedule.release_tick(send_tick)
        out = [base + extra for extra in self.impairments.fate(send_tick, send_tick)]
        stats = self.stats
        stats.sent += 1
        stats.delivered += len(out)
        stats.dropped += not out
        stats.duplicated += len(out) > 1
        for release in out:
            if release < self._latest_release:
                stats.reordered += 1
            self._latest_release = max(self._latest_release, release)
            delay = release - send_tick
            low, high = stats.min_delay_ticks, stats.max_delay_ticks
            stats.min_delay_ticks = delay if low is None else min(low, delay)
            stats.max_delay_ticks = delay if high is None else max(high, delay)
        return out

    def horizon(self, last_send: int) -> int:
        """No sample sent after ``last_send`` is released at or before this tick
        (impairments only add delay)."""
        return self.schedule.release_tick(last_send + 1) - 1


def link_report(link: Link) -> dict[str, int | None]:
    """The link's counters for a summary; ``forwarded`` = delivered copies."""
    st = link.stats
    return {
        "sent": st.sent,
        "forwarded": st.delivered,
        "dropped": st.dropped,
        "duplicated": st.duplicated,
        "reordered": st.reordered,
        "min_delay_ticks": st.min_delay_ticks,
        "max_delay_ticks": st.max_delay_ticks,
    }
