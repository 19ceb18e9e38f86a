"""Publishing from a thread of its own: a real-time loop hands its messages over.

A Zenoh ``put`` costs a side's 1 kHz loop ~35–70 µs of its tick (serialising
and writing the socket in the caller's thread, caches cold after the loop's
sleep), as much as the robot's physics. :class:`BackgroundPublisher` takes
the message in ~1 µs and a sender thread puts it, in the order given. Where
the kernel rations real-time CPU time by cgroup (Docker, DESIGN §7) that
thread runs at normal priority (``--rt-scope loop``) and does not draw on the
loop's budget; a packet leaves some µs later, which the playout margin
(tens of ms) absorbs.

Ports: ``publish(key, data)`` (the wrapped transport's), ``flush()`` (every
message handed over has been put), ``stop()`` (flush, then end the thread);
``thread_policy``: the sender thread's scheduling policy (``os.SCHED_*``) at its
first put, None before. A put that fails in the thread is raised by the next
``publish``/``flush``. Every other attribute is the wrapped transport's.
"""

from __future__ import annotations

import os
import queue
import threading
from typing import Any

_STOP = object()


class BackgroundPublisher:
    """Wraps a transport: its ``publish`` from a sender thread, in order."""

    def __init__(self, transport: Any, name: str = "wavebed-publisher"):
        self.transport = transport
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._idle = threading.Event()
        self._idle.set()
        self._pending = 0
        self._lock = threading.Lock()
        self._error: BaseException | None = None
        self.thread_policy: int | None = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def publish(self, key: str, data: bytes) -> None:
        """Hand ``data`` for ``key`` to the sender thread (put in the order given)."""
        self._raise_error()
        with self._lock:
            self._pending += 1
            self._idle.clear()
        self._queue.put((key, data))

    def flush(self, timeout: float | None = None) -> bool:
        """Wait until every message handed over has been put; False on timeout."""
        done = self._idle.wait(timeout)
        self._raise_error()
        return done

    def stop(self, timeout: float = 5.0, raise_error: bool = True) -> None:
        """Flush, then end the sender thread (the transport stays open); a failed
        put is raised unless ``raise_error`` is False."""
        if self._thread.is_alive():
            self._queue.put(_STOP)
            self._thread.join(timeout)
        if raise_error:
            self._raise_error()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.transport, name)

    def _run(self) -> None:
        get, publish = self._queue.get, self.transport.publish
        while (item := get()) is not _STOP:
            if self.thread_policy is None and hasattr(os, "sched_getscheduler"):
                self.thread_policy = os.sched_getscheduler(0)
            try:
                if self._error is None:
                    publish(*item)
            except BaseException as err:  # handed to the loop's thread
                self._error = err
            with self._lock:
                self._pending -= 1
                if not self._pending:
                    self._idle.set()

    def _raise_error(self) -> None:
        if self._error is not None:
            err, self._error = self._error, None
            raise err
