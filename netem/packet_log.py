"""What a link decided for every packet, logged as it decides (docs/ARCHITECTURE.md "Time and
delay").

One entry per packet the link saw, in the order it saw them (the order of
their send ticks): the packet's send tick, the release tick the delay alone
gives it (``undelayed``: where a lost packet's energy leaves the channel) and
the release tick of each delivered copy (none: lost; two: duplicated). The
in-process run keeps the log of each ``Link`` in memory (a streamed run
forgets what its journal holds); the proxy writes each log to disk as it
grows, chunk after chunk of packets (``netem.chunks/<channel>/``,
:mod:`netem.packet_chunks`), and forgets them. Both turn into per-tick signals
(:class:`TickLog`) that analysis and Rerun read, so no one rebuilds a link to
replay its decisions; the merge reads the proxy's chunks in order
(:class:`netem.packet_chunks.PacketStream`). ``LinkStats.count`` is the one rule
that counts decisions (live in the link; again from a log).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from netem.impairments import MAX_COPIES

NONE = -1  # tick of a copy that was not delivered, of a packet the link never saw
FIELDS = ("sent", "undelayed", "copies", "released")


@dataclass
class LinkStats:
    """A link's counters; ``latest_release``: the latest release tick counted."""

    sent: int = 0
    delivered: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    min_delay_ticks: int | None = None
    max_delay_ticks: int | None = None
    latest_release: int = -1

    def count(self, send_tick: int, releases: list[int]) -> None:
        """Count one packet: the release ticks of its delivered copies, in
        decision order (a copy released before an earlier decided one is
        reordered)."""
        self.sent += 1
        self.delivered += len(releases)
        self.dropped += not releases
        self.duplicated += len(releases) > 1
        for release in releases:
            if release < self.latest_release:
                self.reordered += 1
            self.latest_release = max(self.latest_release, release)
            delay = release - send_tick
            low, high = self.min_delay_ticks, self.max_delay_ticks
            self.min_delay_ticks = delay if low is None else min(low, delay)
            self.max_delay_ticks = delay if high is None else max(high, delay)


COUNTERS = ("sent", "forwarded", "dropped", "duplicated", "reordered")


def running_counts(release: np.ndarray, seen: np.ndarray) -> dict[str, np.ndarray]:
    """:meth:`LinkStats.count` applied to every send tick in turn, as arrays: each
    counter of :data:`COUNTERS` after each send tick (the vector form of the same
    rule, for a whole log at once; ``tests/netem/test_packet_log.py`` holds them
    equal). ``release``: (ticks, MAX_COPIES) release ticks in decision order (−1:
    no copy); ``seen``: the link saw the packet sent at that tick."""
    copies = (release >= 0) & seen[:, None]
    per_tick = copies.sum(axis=1)
    flat = release[copies]  # every delivered copy, in decision order
    latest = np.maximum.accumulate(np.concatenate(([-1], flat)))[:-1]
    row = np.nonzero(copies)[0]
    reordered = np.bincount(row, weights=flat < latest, minlength=len(seen))
    return {
        "sent": np.cumsum(seen),
        "forwarded": np.cumsum(per_tick),
        "dropped": np.cumsum(seen & (per_tick == 0)),
        "duplicated": np.cumsum(per_tick > 1),
        "reordered": np.cumsum(reordered).astype(np.int64),
    }


def stats_report(st: LinkStats) -> dict[str, int | None]:
    """The counters for a report (``forwarded`` = delivered copies)."""
    return {
        "sent": st.sent,
        "forwarded": st.delivered,
        "dropped": st.dropped,
        "duplicated": st.duplicated,
        "reordered": st.reordered,
        "min_delay_ticks": st.min_delay_ticks,
        "max_delay_ticks": st.max_delay_ticks,
    }


class PacketLog:
    """Append-only, one ``record`` per packet (the link calls it); the leading
    packets may be forgotten once saved (``forgotten`` of them so far: packet
    numbers, as :meth:`delivered` and :attr:`total` count, are the whole log's)."""

    def __init__(self) -> None:
        self.sent: list[int] = []  # send tick, per packet
        self.undelayed: list[int] = []  # release tick from the delay alone, per packet
        self.first_copy: list[int] = []  # index in ``released`` of its first copy
        self.released: list[int] = []  # release tick, per delivered copy
        self.forgotten = 0  # leading packets dropped (saved elsewhere)

    @property
    def total(self) -> int:
        """Packets logged since the start, forgotten ones included."""
        return self.forgotten + len(self.sent)

    def record(self, send_tick: int, undelayed: int, releases: list[int]) -> None:
        self.sent.append(send_tick)
        self.undelayed.append(undelayed)
        self.first_copy.append(len(self.released))
        self.released.extend(releases)

    def __len__(self) -> int:
        return len(self.sent)

    def forget_before(self, tick: int) -> None:
        """Drop the leading packets sent before ``tick`` (a streamed run has
        written them to its journal: the log stays as short as the delay)."""
        drop = 0
        while drop < len(self.sent) and self.sent[drop] < tick:
            drop += 1
        self._drop(drop)

    def take(self, packets: int) -> dict[str, list[int]]:
        """The leading ``packets`` packets, then forgotten: the fields of :meth:`arrays`
        as lists (cheap for the proxy's loop; :func:`as_arrays` makes the arrays)."""
        bounds = [*self.first_copy[: packets + 1], len(self.released)][: packets + 1]
        taken = {
            "sent": self.sent[:packets],
            "undelayed": self.undelayed[:packets],
            "copies": [b - a for a, b in itertools.pairwise(bounds)],
            "released": self.released[: bounds[-1]],
        }
        self._drop(packets)
        return taken

    def _drop(self, drop: int) -> None:
        if drop == 0:
            return
        cut = self.first_copy[drop] if drop < len(self.sent) else len(self.released)
        del self.sent[:drop], self.undelayed[:drop], self.first_copy[:drop]
        del self.released[:cut]
        self.first_copy = [c - cut for c in self.first_copy]
        self.forgotten += drop

    def delivered(self, first_packet: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """(send tick, release tick) of each delivered copy of the packets from
        the ``first_packet``-th on (of the whole log; not one forgotten), in the
        order the link decided them."""
        first_packet = max(first_packet - self.forgotten, 0)
        start = self.first_copy[first_packet] if first_packet < len(self) else len(self.released)
        bounds = np.array([*self.first_copy[first_packet:], len(self.released)], dtype=np.int64)
        sends = np.repeat(np.array(self.sent[first_packet:], dtype=np.int64), np.diff(bounds))
        return sends, np.array(self.released[start:], dtype=np.int64)

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as int64 arrays: ``sent``, ``undelayed``, ``copies`` per packet;
        ``released`` per delivered copy, packet after packet."""
        bounds = np.array([*self.first_copy, len(self.released)], dtype=np.int64)
        return {
            "sent": np.array(self.sent, dtype=np.int64),
            "undelayed": np.array(self.undelayed, dtype=np.int64),
            "copies": np.diff(bounds),
            "released": np.array(self.released, dtype=np.int64),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> PacketLog:
        log = cls()
        log.sent, log.undelayed = arrays["sent"].tolist(), arrays["undelayed"].tolist()
        log.first_copy = (np.cumsum(arrays["copies"]) - arrays["copies"]).tolist()
        log.released = arrays["released"].tolist()
        return log


@dataclass(frozen=True)
class TickLog:
    """The log per send tick k of a run (rows = its ticks), as signals.

    ``release[k]`` (rows, MAX_COPIES): release tick of each delivered copy of
    the sample sent at k, in the order the link decided them (−1: no copy;
    all −1: lost). ``undelayed[k]``: the release tick the delay alone gives
    it (−1: the link never saw a sample sent at k).
    """

    release: np.ndarray
    undelayed: np.ndarray

    @classmethod
    def of(cls, log: PacketLog, rows: int, first_tick: int = 0) -> TickLog:
        """Index ``log`` by send tick, for the send ticks [first_tick, first_tick + rows);
        a send tick seen twice keeps its first entry."""
        return PacketIndex(log.arrays()).tick_log(rows, first_tick)

    @staticmethod
    def keys(channel: str) -> tuple[str, str]:
        """Signal names of a channel's log: release ticks, undelayed release tick."""
        return f"{channel}_release_tick", f"{channel}_undelayed_release"

    def signals(self, channel: str) -> dict[str, np.ndarray]:
        release, undelayed = self.keys(channel)
        return {release: self.release, undelayed: self.undelayed}

    @classmethod
    def from_signals(cls, sig: dict[str, np.ndarray], channel: str) -> TickLog:
        release, undelayed = cls.keys(channel)
        return cls(sig[release], sig[undelayed])

    def first_release(self) -> np.ndarray:
        """Per send tick: the earliest release of its copies (−1: none delivered)."""
        delivered = self.release >= 0
        earliest = np.where(delivered, self.release, np.iinfo(np.int64).max).min(axis=1)
        return np.where(delivered.any(axis=1), earliest, NONE)

    def delivered(self) -> tuple[np.ndarray, np.ndarray]:
        """(send tick, release tick) of each delivered copy, send tick after send tick."""
        sends, _ = np.nonzero(self.release >= 0)
        return sends.astype(np.int64), self.release[self.release >= 0]


class PacketIndex:
    """A log's arrays (:meth:`PacketLog.arrays`) sorted by send tick (stably: of a
    send tick seen twice, the first entry first), so that the :class:`TickLog` of
    any stretch of send ticks costs that stretch only (a merge, chunk by chunk)."""

    def __init__(self, arrays: dict[str, np.ndarray]):
        order = np.argsort(arrays["sent"], kind="stable")
        copies = arrays["copies"]
        self.sent, self.undelayed = arrays["sent"][order], arrays["undelayed"][order]
        self.copies, self.offsets = copies[order], (np.cumsum(copies) - copies)[order]
        self.released = arrays["released"]

    def tick_log(self, rows: int, first_tick: int = 0) -> TickLog:
        """The send ticks [first_tick, first_tick + rows)."""
        release = np.full((rows, MAX_COPIES), NONE, dtype=np.int64)
        undelayed = np.full(rows, NONE, dtype=np.int64)
        lo, hi = np.searchsorted(self.sent, [first_tick, first_tick + rows])
        ticks, first = np.unique(self.sent[lo:hi], return_index=True)
        ticks, first = ticks - first_tick, first + lo
        undelayed[ticks] = self.undelayed[first]
        for slot in range(MAX_COPIES):
            has = self.copies[first] > slot
            release[ticks[has], slot] = self.released[self.offsets[first[has]] + slot]
        return TickLog(release, undelayed)
