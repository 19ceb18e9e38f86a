"""The delay a receiver actually saw: (tick − send tick of the sample in use)·dt
(docs/ARCHITECTURE.md "Time and delay")."""

from __future__ import annotations

import numpy as np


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
