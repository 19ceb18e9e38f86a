"""The proxy's live Rerun log: what its links decided, read from their packet logs.

Each ``Direction`` of the proxy calls ``poll`` after it stamped packets
(``Direction.watch``); the recorder reads the new entries of the links' logs
every ``WINDOW`` packets (entities: :mod:`.packets`). In real time the
sends are jobs, one per poll, so no forward waits long.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from wavebed.core.scenario import Scenario
from wavebed.recording.jobs import WINDOW, Jobs
from wavebed.recording.packets import counter_columns, packet_columns
from wavebed.recording.sinks import close, open_stream, send_scalars


class NetemRecorder:
    """Per delivered packet its requested and applied delay; each direction's counters.

    ``directions``: role → the proxy's Direction (``link.log``, ``counters()``,
    ``watch(callback)``); ``delay_of``: role → the channel its output suffers.
    """

    def __init__(
        self, rec, scenario: Scenario, directions: dict[str, Any], delay_of, realtime: bool
    ):
        self.rec, self.scenario, self.delay_of = rec, scenario, delay_of
        self.directions = directions
        self.read = dict.fromkeys(directions, 0)  # packets of each log already sent
        self.jobs = Jobs(realtime)
        for direction in directions.values():
            direction.watch(self.poll)

    def unread(self) -> int:
        return sum(len(d.link.log) - self.read[r] for r, d in self.directions.items())

    def poll(self) -> None:
        """After a stamping: a job (real time), or the new packets once a window is full."""
        if self.jobs and self.jobs.realtime:
            self.jobs.run_one()
        elif self.unread() >= WINDOW:
            self._queue()
        self.jobs.settle()

    def _queue(self) -> None:
        dt = self.scenario.dt
        for role, direction in self.directions.items():
            log, channel, first = direction.link.log, self.delay_of[role], self.read[role]
            if len(log) == first:
                continue
            self.read[role] = len(log)
            sends, releases = log.delivered(first)
            if releases.size:
                cols = packet_columns(self.scenario, channel, sends, releases)
                self.jobs.add(partial(send_scalars, self.rec, releases, dt, cols))
            counts = counter_columns(channel, [direction.counters()])
            at = np.array([log.sent[-1]], dtype=np.int64)
            self.jobs.add(partial(send_scalars, self.rec, at, dt, counts))

    def close(self) -> None:
        self._queue()
        self.jobs.run_all()
        close(self.rec)


def proxy_recorder(
    proxy, scenario: Scenario, options, delay_of: dict[str, str]
) -> NetemRecorder | None:
    """The live log of the proxy (``options``: NodeOptions); None when off."""
    rec = open_stream(options.rerun, options.run, options.out / "netem.rrd")
    if rec is None:
        return None
    return NetemRecorder(rec, scenario, proxy.directions, delay_of, options.mode == "realtime")
