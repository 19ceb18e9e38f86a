"""The proxy's packet logs on disk, and the merge's forward reading of them (docs/ARCHITECTURE.md
"Streamed signals").

The proxy takes the leading packets of each link's :class:`PacketLog` as it
grows (:meth:`PacketLog.take`, lists: cheap in its loop) and its writer thread
makes them arrays (:func:`as_arrays`) and one chunk of
``netem.chunks/<channel>/chunk-<first packet>.npz`` (a
:class:`wavebed.core.chunks.Journal` of packets). Packets are logged in send
order, so :class:`PacketStream` reads a channel's chunks forward, one stretch
of send ticks at a time; :func:`read_logs` joins them whole (tests, tools).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from netem.delay import CHANNELS
from netem.packet_log import FIELDS, PacketIndex, PacketLog, TickLog
from wavebed.core.chunks import Journal


def as_arrays(taken: dict[str, list[int]]) -> dict[str, np.ndarray]:
    """What :meth:`PacketLog.take` gave, as the int64 arrays of :meth:`PacketLog.arrays`."""
    return {name: np.array(values, dtype=np.int64) for name, values in taken.items()}


class PacketStream:
    """One channel's packet chunks (a :class:`Journal` of :meth:`PacketLog.take`
    arrays, in send order) read forward: ``tick_log(rows, first)`` for stretches
    of send ticks in increasing order, with only the packets of the stretch and
    of the chunk being read in memory. No chunks: every tick unseen."""

    def __init__(self, journal: Journal | None):
        self.chunks = iter(journal.chunks()) if journal is not None else iter(())
        self.held: list[dict[str, np.ndarray]] = []  # packets read, not yet served
        self.done = False
        self.served = 0  # send ticks below this were served

    def tick_log(self, rows: int, first_tick: int = 0) -> TickLog:
        stop = first_tick + rows
        while not self.done and self._last_sent() < stop:  # every packet sent before stop
            chunk = next(self.chunks, None)
            self.done = chunk is None
            if chunk is not None and len(chunk[1]["sent"]):
                self.held.append(chunk[1])
        whole = _joined(self.held)
        sent = whole["sent"]
        if sent.size and (np.any(np.diff(sent) < 0) or sent[0] < self.served):
            raise ValueError("the packet log is not in send order")
        tick_log = PacketIndex(whole).tick_log(rows, first_tick)
        keep = int(np.searchsorted(whole["sent"], stop))  # the packets of later ticks
        offset = int(whole["copies"][:keep].sum())
        rest = {"sent": whole["sent"][keep:], "undelayed": whole["undelayed"][keep:]}
        rest |= {"copies": whole["copies"][keep:], "released": whole["released"][offset:]}
        self.held, self.served = [rest], stop
        return tick_log

    def _last_sent(self) -> int:
        sent = [part["sent"] for part in self.held if len(part["sent"])]
        return int(sent[-1][-1]) if sent else -1


def _joined(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    if not parts:
        return {name: np.zeros(0, dtype=np.int64) for name in FIELDS}
    return {name: np.concatenate([p[name] for p in parts]) for name in FIELDS}


def packet_journal(folder: Path, channel: str) -> Journal:
    """Where the proxy writes a channel's packets: ``<folder>/<channel>/``."""
    return Journal(folder / channel)


def read_logs(folder: Path) -> dict[str, PacketLog]:
    """Each channel's whole log from the proxy's chunks in ``folder``
    (``netem.chunks``); an empty log for a channel without any (a proxy killed
    before it saved: no decision, not made-up ones)."""
    logs = {}
    for channel in CHANNELS:
        parts = [columns for _, columns in packet_journal(folder, channel).chunks()]
        logs[channel] = PacketLog.from_arrays(_joined(parts))
    return logs
