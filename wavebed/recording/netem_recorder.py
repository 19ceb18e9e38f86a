"""The proxy's live Rerun log: what its links decided, read from their packet logs.

Two ends (docs/ARCHITECTURE.md "Rerun"). In the proxy, :class:`NetemRecorder`: each
``Direction`` calls ``poll`` after it stamped packets (``Direction.watch``);
every ``WINDOW`` new packets of the links' logs go to the logger process in
one message (:class:`wavebed.recording.live.LivePipe`, non-blocking), so no
forward waits for Rerun. In the logger process, :class:`NetemSender` sends
them as the entities of :mod:`.packets`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from wavebed.core.scenario import Scenario
from wavebed.recording.columns import every_nth
from wavebed.recording.live import WINDOW, LivePipe, LiveReport
from wavebed.recording.packets import counter_columns, packet_columns
from wavebed.recording.side_recorder import say_dropped
from wavebed.recording.sinks import ScalarBatch, close, open_stream, windows_per_send


class NetemRecorder:
    """The proxy's end: per delivered packet its send and release tick; each direction's counters.

    ``directions``: role → the proxy's Direction (``link.log``, ``counters()``,
    ``watch(callback)``); ``delay_of``: role → the channel its output suffers.
    """

    def __init__(self, pipe: LivePipe, directions: dict[str, Any], delay_of: dict[str, str]):
        self.pipe, self.directions, self.delay_of = pipe, directions, delay_of
        self.read = dict.fromkeys(directions, 0)  # packets of each log already handed over
        for role, direction in directions.items():
            direction.watch(lambda role=role: self.poll(role))

    def unread(self) -> int:
        return sum(d.link.log.total - self.read[r] for r, d in self.directions.items())

    def poll(self, role: str) -> int:
        """After a stamping: the new packets once a window is full, else more of what
        waits; returns the packets of ``role``'s log handed over (the proxy may forget them)."""
        if self.unread() >= WINDOW:
            self.hand_over()
        elif self.pipe.pending:
            self.pipe.pump()
        return self.read[role]

    def hand_over(self) -> None:
        """Every packet not yet handed over, to the logger."""
        message, rows = [], 0
        for role, direction in self.directions.items():
            log, first = direction.link.log, self.read[role]
            if log.total == first:
                continue
            self.read[role] = log.total
            sends, releases = log.delivered(first)
            at = int(log.sent[-1])
            message.append((self.delay_of[role], sends, releases, direction.counters(), at))
            rows += releases.size
        if message:
            self.pipe.put(message, rows)

    def close(self) -> LiveReport:
        self.hand_over()
        report = self.pipe.close()
        say_dropped("netem", report)
        return report


class NetemSender:
    """The logger's end: a message's packets into the netem entities; ``every``: decimation."""

    def __init__(self, scenario: Scenario, sink: str, run: str, path: Path, every: int):
        rec = open_stream(sink, run, path)
        assert rec is not None  # the proxy starts no logger when off
        self.rec, self.scenario, self.every = rec, scenario, every
        self.batches: dict[tuple[str, str], ScalarBatch] = {}  # (channel, packets|counters)
        self.per_send, self.messages = windows_per_send(sink), 0

    def handle(self, message: list) -> None:
        for channel, sends, releases, counts, at in message:
            keep = every_nth(releases, self.every)
            cols = packet_columns(self.scenario, channel, sends[keep], releases[keep])
            self._batch(channel, "packets").add(releases[keep], cols)
            at_tick = np.array([at], dtype=np.int64)
            self._batch(channel, "counters").add(at_tick, counter_columns(channel, [counts]))
        self.messages += 1
        if self.messages % self.per_send == 0:
            self.flush()

    def _batch(self, channel: str, kind: str) -> ScalarBatch:
        key = (channel, kind)
        if key not in self.batches:
            self.batches[key] = ScalarBatch(self.rec, self.scenario.dt)
        return self.batches[key]

    def flush(self) -> None:
        for batch in self.batches.values():
            batch.flush()

    def close(self) -> None:
        self.flush()
        close(self.rec)


def proxy_recorder(
    proxy, scenario: Scenario, options, delay_of: dict[str, str]
) -> NetemRecorder | None:
    """The live log of the proxy (``options``: NodeOptions); None when off."""
    if options.rerun == "off":
        return None
    every = getattr(options, "rerun_every", 1)
    spec = ("netem", scenario, options.rerun, options.run, options.out / "netem.rrd", every)
    pipe = LivePipe(spec, options.mode == "realtime")
    return NetemRecorder(pipe, proxy.directions, delay_of)
