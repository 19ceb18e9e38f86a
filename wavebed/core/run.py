"""What a run produced, in every mode, before analysis: its signals (:class:`RawRun`)
and how it ended (:class:`EndedBy`)."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from wavebed.core.chunks import Journal
from wavebed.core.failure import BlockFailure
from wavebed.core.resolved import ResolvedScenario


class EndedBy(enum.StrEnum):
    """How a run ended (``ended_by`` in summary.json and the node reports)."""

    FINISHED = "finished"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"
    PEER_LOST = "peer lost"
    ERROR = "error"


# What steps an in-process run's ticks: the compiled loop over the blocks' compiled ticks
# where it runs the scenario (wavebed.native), else the Python loop; auto chooses so.
ENGINES = ("auto", "compiled", "python")


@dataclass
class RawRun:
    """Per-tick signals of a run and its cost.

    ``resolved``: the scenario the run ran, resolved for its robot (analysis
    reads its per-joint vectors; the robot's kinetic energy is a signal, so
    analysis needs no robot model). ``network``: per channel (T1, T2), the
    link counters and the receiver's late and stale counts. ``journal``: a
    streamed run's signals (``signals`` is then empty, docs/ARCHITECTURE.md "Streamed signals").
    ``engine``: what stepped an in-process run's ticks (``compiled``, or ``python (why)``).
    ``failure``: the block's exception that ended an in-process run by an error.
    """

    signals: dict[str, np.ndarray]
    steps: int
    diverged: bool
    wall_time_s: float
    ended_by: EndedBy
    resolved: ResolvedScenario
    network: dict = field(default_factory=dict)
    journal: Journal | None = None
    engine: str = ""
    failure: BlockFailure | None = None
