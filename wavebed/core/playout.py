"""The receiver's playout buffer: newest released sample wins (docs/ARCHITECTURE.md "Time and
delay").

Samples arrive stamped with their send tick and release tick, in any order.
At tick t the buffer hands out the newest sample whose release tick ≤ t. A
sample that is released but older than the one already in use is dropped
(counted), so reordering never moves a signal backwards. Before anything
has been released the output is zeros (signals are zero for t < 0).

The buffer's state is a few arrays (:class:`Pending`: a binary heap of
(release, send, push count) keys and their payloads, and the counters); the
compiled :func:`push` and :func:`take` (``@njit(cache=True)``) act on them, from the
in-process compiled loop (wavebed/native/loop.py) and from :class:`PlayoutBuffer`
(the split nodes, the Python loop): one implementation.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from wavebed.core.effective_delay import effective_delay
from wavebed.core.ports import Sample
from wavebed.core.scattering import dot

COUNT, PUSHED, SEND_TICK, STALE = 0, 1, 2, 3  # the slots of Pending.meta


class Pending(NamedTuple):
    """A buffer's state: ``keys`` (capacity, 3) int64 (release tick, send tick, push
    count) in heap order, ``payloads`` (capacity, width) beside them, and ``meta``
    (int64): how many are pending, pushes so far, the send tick in use (−1 before
    any), stale samples dropped."""

    keys: np.ndarray
    payloads: np.ndarray
    meta: np.ndarray


def pending_for(width: int, capacity: int = 64) -> Pending:
    """An empty buffer's state for payloads of ``width`` floats."""
    meta = np.zeros(4, dtype=np.int64)
    meta[SEND_TICK] = -1
    return Pending(np.zeros((capacity, 3), np.int64), np.zeros((capacity, width)), meta)


def grown(state: Pending, room: int) -> Pending:
    """``state``, or a copy with room for ``room`` more pending samples."""
    count, capacity = int(state.meta[COUNT]), state.keys.shape[0]
    if count + room <= capacity:
        return state
    size = max(2 * capacity, count + room)
    keys = np.zeros((size, 3), np.int64)
    payloads = np.zeros((size, state.payloads.shape[1]))
    keys[:count], payloads[:count] = state.keys[:count], state.payloads[:count]
    return Pending(keys, payloads, state.meta)


@njit(cache=True)
def _before(keys, i, j):
    """Key i sorts before key j: (release, send, push count) compared in order."""
    for c in range(3):
        if keys[i, c] != keys[j, c]:
            return keys[i, c] < keys[j, c]
    return False


@njit(cache=True)
def _swap(keys, payloads, i, j):
    for c in range(3):
        keys[i, c], keys[j, c] = keys[j, c], keys[i, c]
    for c in range(payloads.shape[1]):
        payloads[i, c], payloads[j, c] = payloads[j, c], payloads[i, c]


@njit(cache=True)
def push(keys, payloads, meta, release_tick, send_tick, payload):
    """Hold a copy of ``payload`` until its release tick (room made by :func:`grown`)."""
    i = meta[COUNT]
    keys[i, 0], keys[i, 1], keys[i, 2] = release_tick, send_tick, meta[PUSHED]
    payloads[i, :] = payload
    meta[COUNT] += 1
    meta[PUSHED] += 1
    while i > 0:  # sift up
        parent = (i - 1) // 2
        if not _before(keys, i, parent):
            break
        _swap(keys, payloads, i, parent)
        i = parent


@njit(cache=True)
def _pop(keys, payloads, meta):
    """Remove the first key (its row moved to the end, index COUNT after)."""
    last = meta[COUNT] - 1
    _swap(keys, payloads, 0, last)
    meta[COUNT] = last
    i = 0
    while True:  # sift down
        a, b, first = 2 * i + 1, 2 * i + 2, i
        if a < last and _before(keys, a, first):
            first = a
        if b < last and _before(keys, b, first):
            first = b
        if first == i:
            return last
        _swap(keys, payloads, i, first)
        i = first


@njit(cache=True)
def take(keys, payloads, meta, tick, wave_width, value):
    """Release every sample due at ``tick``: the newest (by send tick) goes into
    ``value``; an older one is dropped (counted). Returns (fresh, unused_energy):
    a newer sample than before is in use, and ½|x|² of the first ``wave_width``
    values of each sample adopted at this tick but superseded at it."""
    before = meta[SEND_TICK]
    unused = 0.0
    while meta[COUNT] > 0 and keys[0, 0] <= tick:
        row = _pop(keys, payloads, meta)
        send = keys[row, 1]
        if send > meta[SEND_TICK]:
            if meta[SEND_TICK] != before and wave_width:  # adopted now, never used
                unused += 0.5 * dot(value[:wave_width], value)
            value[:] = payloads[row]
            meta[SEND_TICK] = send
        else:
            meta[STALE] += 1
    return meta[SEND_TICK] != before, unused


class PlayoutBuffer:
    """Ports: push(release_tick, send_tick, payload); take(t) → the Sample in use.

    The Sample of ``take(t)``: the newest payload released at or before t, its
    send tick (−1 before any), whether it is newer than the one the previous
    ``take`` handed out (``fresh``: the receiver's loss policy and watchdog act
    on ticks that are not), and ``unused_energy``, ½|x|² of the first
    ``wave_width`` values of every sample this ``take`` released but
    superseded by a newer one (delivered, never used: the budget of a passive
    hold, wavebed/core/loss.py). ``send_tick`` stays readable between takes.
    A fresh Sample's value is a new array; a held one is the same array.
    """

    def __init__(self, width: int, wave_width: int = 0):
        self.value = np.zeros(width)
        self.wave_width = wave_width
        self.state = pending_for(width)
        self._next = np.zeros(width)  # the value a fresh take writes into
        # load (or compile) them now, not on the first tick; a received frame is read-only
        scratch, frozen = pending_for(width, 2), np.zeros(width)
        frozen.flags.writeable = False
        push(*scratch, 0, 0, self.value)
        push(*scratch, 0, 0, frozen)
        take(*scratch, 0, wave_width, np.zeros(width))

    def push(self, release_tick: int, send_tick: int, payload: np.ndarray) -> None:
        """Hold a copy of the sample until its release tick."""
        if payload.dtype != np.float64:
            payload = np.asarray(payload, dtype=float)
        state = self.state
        if state.meta[COUNT] == state.keys.shape[0]:
            state = self.state = grown(state, 1)
        push(*state, release_tick, send_tick, payload)

    def take(self, tick: int) -> Sample:
        """The newest sample released at or before ``tick`` (held in place)."""
        following = self._next
        fresh, unused = take(*self.state, tick, self.wave_width, following)
        if fresh:
            self.value, self._next = following, np.empty_like(following)
        return Sample(self.value, fresh, unused, self.send_tick)

    @property
    def send_tick(self) -> int:
        """The send tick of the sample in use (−1 before any)."""
        return int(self.state.meta[SEND_TICK])

    @property
    def stale_dropped(self) -> int:
        """Samples released older than the one in use, dropped."""
        return int(self.state.meta[STALE])

    def effective_delay(self, tick: int, dt: float) -> float:
        """Age of the sample in use at ``tick``, s; NaN before any (core.run.effective_delay)."""
        return float(effective_delay(np.array([self.send_tick]), dt, first_tick=tick)[0])

    @property
    def pending(self) -> int:
        """Samples received but not yet released."""
        return int(self.state.meta[COUNT])
