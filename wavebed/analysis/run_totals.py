"""A run's summary numbers over its rows, chunk after chunk (docs/ARCHITECTURE.md
"Streamed signals"): the verdict
(status, final error, settling, storage), safe-mode time and the minima of the
passivity signals.

Each object carries what it needs of the rows before (the last tick above the
tolerance, the running minimum of S, ...), so a run held whole
(:mod:`wavebed.analysis.metrics`: one chunk) and a streamed one
(:mod:`wavebed.analysis.stream`) give the same numbers.
"""

from __future__ import annotations

import math

import numpy as np

from wavebed.core.chunks import Columns


class Verdict:
    """Status, final error, settling and storage over a run's rows (needs q, qdot, S;
    and ``qd`` when the run follows a reference q_d(t): the error is then to it).

    ``converged``: |q − q_d|∞ ≤ converge_tol and |q̇|∞ ≤ velocity_tol at every tick
    of the final ``window`` rows (at least the last tick). ``settling_time`` (s):
    from then on |q − q_d|∞ ≤ converge_tol, for a converged run only.
    """

    def __init__(
        self, qd: np.ndarray, converge_tol: float, dt: float, velocity_tol: float, window: int
    ):
        self.qd, self.tol, self.dt = qd, converge_tol, dt
        self.velocity_tol, self.window = velocity_tol, max(1, window)
        self.rows = 0
        self.finite = True
        self.last_above = -1  # last row with |q − q_d|∞ above the tolerance (or NaN)
        self.last_fast = -1  # last row with |q̇|∞ above velocity_tol (or NaN)
        self.max_abs_q = -math.inf
        self.storage_first = self.storage_last = math.nan
        self.storage_min = math.inf
        self.max_rise = -math.inf
        self.q_end = self.qdot_end = self.qd_end = np.full(len(qd), np.nan)

    def step(self, sig: Columns) -> None:
        q, qdot = sig["q"], sig["qdot"]
        rows = q.shape[0]
        if rows == 0:
            return
        qd = sig.get("qd", self.qd)
        self.finite &= bool(np.all(np.isfinite(q)) and np.all(np.isfinite(qdot)))
        above = np.nonzero(~(np.max(np.abs(q - qd), axis=1) <= self.tol))[0]
        if above.size:
            self.last_above = self.rows + int(above[-1])
        fast = np.nonzero(~(np.max(np.abs(qdot), axis=1) <= self.velocity_tol))[0]
        if fast.size:
            self.last_fast = self.rows + int(fast[-1])
        self.max_abs_q = float(np.maximum(self.max_abs_q, np.max(np.abs(q))))  # NaN stays
        self.q_end, self.qdot_end = q[-1].copy(), qdot[-1].copy()
        self.qd_end = np.array(qd[-1] if qd.ndim == 2 else qd, dtype=float)
        storage = sig["S"]
        if self.rows == 0:
            self.storage_first = float(storage[0])
        self.storage_last = float(storage[-1])
        low = np.minimum.accumulate(np.concatenate(([self.storage_min], storage)))[1:]
        self.storage_min = float(low[-1])
        self.max_rise = float(np.maximum(self.max_rise, np.max(storage - low)))
        self.rows += rows

    def result(self, diverged: bool) -> dict:
        """``metrics.verdict``'s dictionary."""
        tail_start = max(self.rows - self.window, 0)
        if diverged or not self.finite:
            status = "diverged"
        elif self.rows and self.last_above < tail_start and self.last_fast < tail_start:
            status = "converged"
        else:
            status = "bounded"
        settled_at = self.last_above + 1
        return {
            "status": status,
            "final_error": _floats(self.q_end - self.qd_end),
            "final_velocity": _floats(self.qdot_end),
            "max_abs_q": _num(self.max_abs_q),
            "settling_time": settled_at * self.dt if status == "converged" else None,
            "storage_initial": _num(self.storage_first),
            "storage_final": _num(self.storage_last),
            "storage_max_rise": _num(self.max_rise),
        }


def verdict_of(resolved) -> Verdict:
    """The scenario's running verdict (its tolerances and final window)."""
    scenario = resolved.scenario
    ev = scenario.evaluation
    window = int(round(ev.converge_window / scenario.dt))
    return Verdict(resolved.qd, ev.converge_tol, scenario.dt, ev.velocity_tol, window)


class SafeMode:
    """Safe-mode entries and ticks, from the robot's logged flag ``safe_mode``."""

    def __init__(self, dt: float):
        self.dt, self.entries, self.ticks, self.before = dt, 0, 0, False

    def step(self, flag: np.ndarray) -> None:
        if flag.size == 0:
            return
        safe = flag > 0.5
        self.entries += int(np.sum(safe[1:] & ~safe[:-1]) + (safe[0] and not self.before))
        self.ticks += int(np.sum(safe))
        self.before = bool(safe[-1])

    def result(self) -> dict:
        return {"safe_mode_entries": self.entries, "safe_mode_time_s": float(self.ticks) * self.dt}


class Minima:
    """The minimum of each named signal over a run (NaN stays NaN)."""

    def __init__(self, names: tuple[str, ...]):
        self.names, self.low = names, dict[str, float]()

    def step(self, sig: Columns) -> None:
        for name in self.names:
            if sig[name].size:
                low = np.min(sig[name])
                self.low[name] = float(np.minimum(self.low.get(name, low), low))

    def result(self) -> dict:
        return {n: _num(self.low[n]) if n in self.low else None for n in self.names}


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _floats(v: np.ndarray) -> list[float | None]:
    return [_num(x) for x in v]
