"""Ctrl-C and SIGTERM during an in-process run: taken at a tick's edge, held during the save.

A :class:`Stops` entered around a run (main thread only; elsewhere it is
inert) handles SIGINT and SIGTERM by the run's phase:

- ``before`` the first tick (loading, the model, the checks): the signal
  raises KeyboardInterrupt, as Python's own handler does: nothing ran;
- in the ``loop``: the signal is noted (``requested``) and the loop stops at
  the end of the tick (the compiled loop between two kernel calls, each sized
  to return within :data:`wavebed.native.loop.SEGMENT_S`); while the loop
  steps blocks of Python code (``inside``) it raises KeyboardInterrupt there
  instead, so a slow block is left at once and the tick it was in is dropped;
- after the loop (``save``: analysis, signals.npz, figure, summary.json, Rerun):
  the signal is only noted, however many arrive, so the result is written
  whole; ``on_held(name)`` is told of the first one (``os.write``-safe).

A signal the process ignored when it was entered (``nohup``) stays ignored.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from types import FrameType

BEFORE, LOOP, SAVE = "before", "loop", "save"
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Stops:
    """SIGINT and SIGTERM by phase (module doc); ``received``: their names, in order."""

    def __init__(self, on_held: Callable[[str], None] | None = None):
        self.phase = BEFORE
        self.requested = False  # the loop stops at the end of its tick
        self.inside = False  # the loop is stepping Python blocks: a signal raises there
        self.received: list[str] = []
        self.held = False  # a signal came after the loop: held until the result was written
        self.on_held = on_held
        self._previous: dict[int, object] = {}

    def __enter__(self) -> Stops:
        if threading.current_thread() is threading.main_thread():
            for signum in SIGNALS:
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    self._previous[signum] = signal.signal(signum, self._take)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]
        self._previous.clear()

    def loop_started(self) -> None:
        """The first tick starts: from now on a signal stops the loop at a tick's edge."""
        self.phase = LOOP

    def loop_ended(self) -> None:
        """The loop returned: from now on a signal waits until the result is written."""
        self.phase, self.inside = SAVE, False

    def _take(self, signum: int, frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        self.received.append(name)
        if self.phase == BEFORE:
            raise KeyboardInterrupt(name)
        self.requested = True
        if self.phase == LOOP and self.inside:
            self.inside = False  # a second signal while this one unwinds is only noted
            raise KeyboardInterrupt(name)
        if self.phase == SAVE and not self.held:
            self.held = True
            if self.on_held is not None:
                self.on_held(name)
