"""Live Rerun work as small jobs, so a real-time node never runs a tick late.

The live recorders (side nodes, proxy) gather their new rows every
``WINDOW`` ticks (or packets) and cut the sends into jobs. In virtual time
every job runs at once; in real time the node runs at most one per tick (or
per stamped packet), and none in a tick that started late.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable

WINDOW = 100  # ticks (or packets) per send (100 ms at 1 kHz)
GROUP = 4  # entities per real-time job (~130 µs: ~40 µs a call + ~25 µs an entity)
LATE_S = 0.2e-3  # real time: a tick that started this late does no Rerun work...
BACKLOG = 200  # ... unless this many jobs wait (about 20 windows)

Job = Callable[[], None]


class Jobs:
    """Rerun sends in order: all at once in virtual time, one at a time in real time."""

    def __init__(self, realtime: bool):
        self.realtime = realtime
        self.queue: deque[Job] = deque()

    def __len__(self) -> int:
        return len(self.queue)

    def add(self, job: Job) -> None:
        self.queue.append(job)

    def add_first(self, jobs: Iterable[Job]) -> None:
        """Jobs to run before any queued one (in their order)."""
        self.queue.extendleft(reversed(list(jobs)))

    def run_one(self) -> None:
        self.queue.popleft()()

    def run_all(self) -> None:
        """Every job, including those a job queues."""
        while self.queue:
            self.run_one()

    def settle(self) -> None:
        """Virtual time: run what is queued now (real time leaves it for later ticks)."""
        if not self.realtime:
            self.run_all()
