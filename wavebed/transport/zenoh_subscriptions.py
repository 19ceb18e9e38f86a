"""The two Zenoh subscriptions behind :class:`~wavebed.transport.zenoh_transport.ZenohTransport`.

:class:`ZenohSubscription` reads a bounded FIFO channel (polled, or blocking
in Zenoh); :class:`QueueSubscription` is fed by a callback into a queue, so
its ``recv(timeout)`` is a real timed wait. The trade-offs are in the
transport's module doc.
"""

from __future__ import annotations

import contextlib
import os
import queue
import time

import zenoh

from wavebed.transport.base import TransportClosed

_yield_cpu = getattr(os, "sched_yield", lambda: time.sleep(0))
SPIN_S = 0.0  # s a recv polls, yielding the CPU, before it blocks or sleeps
POLL_S = 50e-6  # s between polls of a recv(timeout) after the spin
FIFO_CAPACITY = 4096  # messages held per subscription before Zenoh's thread blocks


class QueueSubscription:
    """Messages on one key expression, handed by a Zenoh callback to a queue.

    ``recv(timeout)`` is then a real timed wait (a futex, no polling), which
    the proxy uses while the sides join and in virtual time, so it waits
    without spending a core on polls (in real time it wakes once a tick and
    drains with ``try_recv``). Closed with the transport.
    """

    def __init__(self, session: zenoh.Session, key: str):
        self.key = key
        self._queue: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
        self._sub = session.declare_subscriber(key, self._deliver)
        self._closed = False

    def _deliver(self, sample: zenoh.Sample) -> None:
        self._queue.put(sample.payload.to_bytes())

    def try_recv(self) -> bytes | None:
        return self.recv(timeout=0.0)

    def recv(self, timeout: float | None = None) -> bytes | None:
        if self._closed:
            raise TransportClosed(f"subscription {self.key} is closed")
        try:
            data = self._queue.get(timeout=timeout) if timeout else self._queue.get_nowait()
        except queue.Empty:
            return None
        if data is None:
            raise TransportClosed(f"subscription {self.key} is closed")
        return data

    def close(self) -> None:
        if not self._closed:
            self._mark_closed()
            self._sub.undeclare()

    def _mark_closed(self) -> None:
        """The session is closing: wake any waiter; the session undeclares us."""
        self._closed = True
        self._queue.put(None)


class ZenohSubscription:
    """Messages on one key expression, from a FIFO channel of ``capacity``."""

    def __init__(
        self,
        session: zenoh.Session,
        key: str,
        capacity: int = FIFO_CAPACITY,
        spin_s: float = SPIN_S,
        poll_s: float = POLL_S,
    ):
        self.key = key
        self._sub = session.declare_subscriber(key, zenoh.handlers.FifoChannel(capacity))
        self._spin_s = spin_s
        self._poll_s = poll_s
        self._closed = False

    def try_recv(self) -> bytes | None:
        """The next message if one is waiting, else None."""
        if self._closed:
            raise TransportClosed(f"subscription {self.key} is closed")
        try:
            sample = self._sub.try_recv()
        except zenoh.ZError as err:
            raise TransportClosed(f"subscription {self.key}: {err}") from None
        return None if sample is None else sample.payload.to_bytes()

    def recv(self, timeout: float | None = None) -> bytes | None:
        """The next message, waiting at most ``timeout`` s (None: until closed).

        Polls ``try_recv`` for ``spin_s`` (default 0), yielding the CPU between
        polls; then blocks in Zenoh (timeout None) or polls every ``poll_s``.
        """
        data = self.try_recv()
        start = time.perf_counter()
        while data is None:
            waited = time.perf_counter() - start
            if timeout is not None and waited >= timeout:
                return None
            if waited < self._spin_s:
                _yield_cpu()
            elif timeout is None:
                return self._recv_blocking()
            else:
                time.sleep(min(self._poll_s, timeout - waited))
            data = self.try_recv()
        return data

    def _recv_blocking(self) -> bytes:
        if self._closed:
            raise TransportClosed(f"subscription {self.key} is closed")
        try:
            return self._sub.recv().payload.to_bytes()
        except zenoh.ZError as err:
            raise TransportClosed(f"subscription {self.key}: {err}") from None

    def close(self) -> None:
        """Undeclare the subscriber (idempotent).

        While another thread is blocked in ``recv()`` Zenoh cannot undeclare
        it (PyO3 "Already borrowed"); the undeclaration then waits for the
        session to close, which wakes that ``recv()`` with TransportClosed.
        """
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(RuntimeError):
            self._sub.undeclare()

    def _mark_closed(self) -> None:
        self._closed = True
