"""What a run produced, in every mode, before analysis."""

from __future__ import annotations

import enum
import hashlib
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


def effective_delay(sent: np.ndarray, dt: float, first_tick: int = 0) -> np.ndarray:
    """(tick − send tick of the sample in use)·dt, s; NaN while nothing had arrived.

    ``sent[i]`` is the send tick of the sample a receiver used at tick
    ``first_tick + i`` (−1 before the first one): the delay it actually saw
    (docs/ARCHITECTURE.md "Time and delay"). The one place this age is computed (loop, merge,
    status line, Rerun).
    """
    ticks = np.arange(first_tick, first_tick + sent.shape[0])
    return np.where(sent < 0, np.nan, (ticks - sent) * dt)


SEND_TICKS = {"T1_send_tick": "T1_effective", "T2_send_tick": "T2_effective"}


def effective_delays(sig: dict[str, np.ndarray], dt: float, first_tick: int = 0) -> dict:
    """``sig`` with the send ticks in use (:data:`SEND_TICKS`: the controller's
    T1 and the robot's T2) replaced by the effective delays, rows from ``first_tick``."""
    out = {name: v for name, v in sig.items() if name not in SEND_TICKS}
    for sent, delay in SEND_TICKS.items():
        out[delay] = effective_delay(sig[sent], dt, first_tick)
    return out


def run_id_from_name(name: str) -> int:
    """A stable u64 run id from a run name (BLAKE2b, 8 bytes, little-endian)."""
    digest = hashlib.blake2b(name.encode("utf-8"), digest_size=8).digest()
    return int.from_bytes(digest, "little")


def run_hex(run: int) -> str:
    """The run id as 16 lowercase hex digits (for key expressions, Rerun ids)."""
    return f"{run:016x}"
