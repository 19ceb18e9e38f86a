"""Typed ports: what goes into a side block each tick and what comes out.

A side block (the robot side, the controller side, or a block a user brings)
is driven the same way by the in-process loop (:mod:`wavebed.core.loop`) and
by the split runtime (``wavebed.split.side.node.SideNode.tick``):

    sample = buffer.take(k)            # a Sample: the receiver's view at tick k
    output = block.step(k, sample)     # an Output: the sent vector and the signals
    send(k, output.sent); log(k, *output.signals)

Ports (docs/ARCHITECTURE.md "Blocks and nodes"), in the style of Drake's ``@system`` blocks:

    received ──► [ block ] ──► sent
                    └──► signals (named, logged every tick)

The block declares the widths once, in :class:`Ports`; the contract checker
(:mod:`wavebed.core.contract`) verifies that what it returns matches them.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np


class Sample(NamedTuple):
    """The received vector a block uses at tick k (docs/ARCHITECTURE.md "Time and delay").

    ``value``: the newest released sample (zeros before the first one; the
    receiver keeps it, a block must not change it). ``fresh``: a newer sample
    was released at k (else the block takes its loss path). ``unused_energy``:
    ½|x|² of the wave part of samples released at k but superseded unused
    (the budget of ``passive_hold``, wavebed/core/loss.py). ``send_tick``: the
    send tick of ``value`` (−1 before any).
    """

    value: np.ndarray
    fresh: bool
    unused_energy: float
    send_tick: int


class Output(NamedTuple):
    """What a block hands out at tick k: the vector it sends and its signals.

    ``signals`` is the block's own NamedTuple; its fields are the names and
    its order the order of :attr:`Ports.signals`. Arrays are fresh every tick
    and never changed afterwards (the signal log keeps references).
    """

    sent: np.ndarray
    signals: Any


@dataclass(frozen=True)
class Ports:
    """A block's declared widths (floats; signal width 0 means a scalar).

    ``received``/``sent``: floats per received/sent vector. ``signals``:
    (name, width) in output order. ``wave``: how many leading floats of the
    received vector are a wave (0: none, direct transmission). ``loss_policy``:
    what a stale tick does with that wave (``zero``, ``hold`` or
    ``passive_hold``, wavebed/core/loss.py; a block without a wave holds).
    ``torque``: the name of the signal that reaches the plant (N·m), if any.
    """

    received: int
    sent: int
    signals: tuple[tuple[str, int], ...]
    wave: int = 0
    loss_policy: str = "hold"
    torque: str | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.signals)

    def widths(self) -> dict[str, int]:
        """Signal name → width, in output order (what a SignalLog takes)."""
        return dict(self.signals)


def signal_widths(
    names: tuple[str, ...], n: int, scalars: Collection[str] = ()
) -> tuple[tuple[str, int], ...]:
    """(name, width) for ``names``: n per joint, 0 for the names in ``scalars``."""
    return tuple((name, 0 if name in scalars else n) for name in names)


class SideBlock(Protocol):
    """A side block: pure, no clock reads and no I/O (docs/ARCHITECTURE.md "Blocks and nodes").

    ``step(k, sample)`` computes tick k from the sample in use and advances
    the block's state by one period; ``diverged(limit)`` says whether the
    state of the last tick left the bound (blocks without a plant: False).
    """

    ports: Ports

    def step(self, tick: int, received: Sample) -> Output: ...

    def diverged(self, limit: float) -> bool: ...
