"""The in-process channel (LoopbackChannel): the proxy's link (release rule and impairments)
plus the receiver's playout buffer.

The split-process proxy runs the same ``Link`` and the receiving node keeps
a ``PlayoutBuffer``; in one process both halves sit here, so every mode
shares the same mechanisms and the same seeded impairments.
"""

from __future__ import annotations

import numpy as np

from netem.link import Link
from wavebed.core.playout import PlayoutBuffer
from wavebed.core.ports import Sample


class LoopbackChannel:
    """Ports: send(tick, payload); the receiver takes its Sample with ``receive(tick)``."""

    def __init__(self, link: Link, width: int, wave_width: int = 0):
        self.link = link
        self.buffer = PlayoutBuffer(width, wave_width)

    def send(self, tick: int, payload: np.ndarray) -> None:
        """Hand ``payload`` over: the sender must not change it afterwards
        (the blocks return a fresh array every tick)."""
        for release in self.link.releases(tick):
            self.buffer.push(release, tick, payload)

    def receive(self, tick: int) -> Sample:
        """The receiver's Sample in use at ``tick`` (its playout buffer)."""
        return self.buffer.take(tick)
