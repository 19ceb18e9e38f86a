"""One direction of the proxy's link: its samples stamped with their release ticks
(``ReleaseSchedule``, docs/ARCHITECTURE.md "Time and delay"), its counters, and its packet
log to disk in chunks."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from netem.link import Link, link_report
from netem.packet_chunks import as_arrays
from wavebed.split.protocol import wire_block
from wavebed.split.protocol.wire import Channel
from wavebed.split.results.checkpoints import Checkpoints

DELAY_OF = {"robot": "T1", "controller": "T2"}  # the delay a side's output suffers
FORWARD_SLACK_S = 1e-3  # real time: a sample sent later than this after its due time counts
PACKET_CHUNK = 5000  # packets per chunk of a direction's log on disk (5 s at 1 kHz)


@dataclass
class Direction:
    """One direction of the link (delay and impairments) and its counters.

    The link logs what it decides for every packet (``link.log``); a watcher
    (``watch``: the Rerun recorder) is called after each stamping and reads
    the new entries of that log, saying how far it has read. With ``chunks``
    (the proxy's), every :data:`PACKET_CHUNK` packets every watcher has read
    go to disk off the loop and leave the log (docs/ARCHITECTURE.md "Streamed signals"): memory
    stays flat.
    """

    link: Link
    chunks: Checkpoints | None = None  # netem.chunks/<channel>/ (results.parts.packets_folder)
    late_forward: int = 0  # samples sent more than FORWARD_SLACK_S after their due time
    worst_forward: float = 0.0  # s: the latest any sample went out past its due time
    watchers: list[Callable[[], int]] = field(default_factory=list)

    def watch(self, callback: Callable[[], int]) -> None:
        """Call ``callback()`` after every stamping; it returns the packets it has read."""
        self.watchers.append(callback)

    def save_packets(self, least: int = 1, everything: bool = False) -> None:
        """Queue the packets every watcher has read (``everything``: all), if at
        least ``least`` (a chunk)."""
        log = self.link.log
        watchers = () if everything else self.watchers
        read = min((callback() for callback in watchers), default=log.total)
        if self.chunks is not None and read - log.forgotten >= least:
            self.chunks.put(log.forgotten, log.take(read - log.forgotten), make=as_arrays)

    def counters(self) -> dict[str, int | None]:
        """The link's counters and the packets forwarded after their due time."""
        return {**link_report(self.link), "forwarded_after_due": self.late_forward}

    def report(self) -> dict[str, Any]:
        """The counters and the worst forwarding lateness (ms), for the proxy's report."""
        return {**self.counters(), "forward_lateness_max_ms": 1e3 * self.worst_forward}

    def forwarded(self, lateness: float) -> None:
        """Real time: a sample went out ``lateness`` s after its due time (release
        tick − margin, the proxy's clock): it reaches its receiver in time while
        lateness + transit + clock offset < margin."""
        self.worst_forward = max(self.worst_forward, lateness)
        if lateness > FORWARD_SLACK_S:
            self.late_forward += 1

    def releases(self, send_tick: int) -> list[int]:
        """The release ticks of the delivered copies of a sample (none if lost)."""
        releases = self.link.releases(send_tick)
        self._stamped()
        return releases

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
        if len(self.link.log) >= PACKET_CHUNK:
            self.save_packets(PACKET_CHUNK)
