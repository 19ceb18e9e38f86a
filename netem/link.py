"""One direction of the emulated link: delay (release rule) plus impairments.

The proxy node and the in-process channel both call ``releases`` for each
sample sent, so every mode loses, duplicates and reorders the same packets.
The link logs every decision (``log``, :mod:`netem.packet_log`): analysis
and Rerun read that log. Counters (sent, delivered, dropped, duplicated,
reordered) go to the summary.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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

    def horizon(self, last_send: int) -> int:
        """No sample sent after ``last_send`` is released at or before this tick
        (impairments only add delay)."""
        return self.schedule.release_tick(last_send + 1) - 1


def link_report(link: Link) -> dict[str, int | None]:
    """The link's counters for a summary; ``forwarded`` = delivered copies."""
    return stats_report(link.stats)
