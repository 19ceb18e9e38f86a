"""What a run produced, in every mode, before analysis."""

from __future__ import annotations

import enum
import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class EndedBy(enum.StrEnum):
    """How a run ended (``ended_by`` in summary.json and the node reports)."""

    FINISHED = "finished"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"
    PEER_LOST = "peer lost"
    ERROR = "error"


@dataclass
class RawRun:
    """Per-tick signals of a run and its cost.

    ``network``: per channel (T1, T2), the link counters and the receiver's
    late and stale counts. ``model``: the robot model the run used (analysis
    needs M(q) for the kinetic energy).
    """

    signals: dict[str, np.ndarray]
    steps: int
    diverged: bool
    wall_time_s: float
    ended_by: EndedBy
    model: Any
    network: dict = field(default_factory=dict)


def effective_delay(sent: np.ndarray, dt: float) -> np.ndarray:
    """(tick − send tick of the sample in use)·dt, s; NaN while nothing had arrived.

    ``sent[k]`` is the send tick of the sample a receiver used at tick k
    (−1 before the first one): the delay it actually saw (DESIGN §3).
    """
    return np.where(sent < 0, np.nan, (np.arange(sent.shape[0]) - sent) * dt)


def run_id_from_name(name: str) -> int:
    """A stable u64 run id from a run name (BLAKE2b, 8 bytes, little-endian)."""
    digest = hashlib.blake2b(name.encode("utf-8"), digest_size=8).digest()
    return int.from_bytes(digest, "little")


def run_hex(run: int) -> str:
    """The run id as 16 lowercase hex digits (for key expressions, Rerun ids)."""
    return f"{run:016x}"
