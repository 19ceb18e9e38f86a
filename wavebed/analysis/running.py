"""The analysis of a run chunk after chunk, in order (docs/ARCHITECTURE.md "Streamed signals").

Every quantity that needs the past of the run carries it from one chunk to
the next: the running sums of the port energies and of the energy in flight
(the same additions in the same order as one ``np.cumsum`` over the whole
run, so the bits do not depend on the chunk size), the samples still in
flight, the running minimum of S, the last tick above the convergence
tolerance. :mod:`wavebed.analysis.metrics` runs the same objects over a run
held whole (one chunk), so there is one mechanism for both.
"""

from __future__ import annotations

import math

import numpy as np

from netem.packet_log import TickLog

Columns = dict[str, np.ndarray]


def running_sum(carry: float, values: np.ndarray, first: bool) -> np.ndarray:
    """``np.cumsum`` continued from ``carry`` (the sum of the rows before):
    sequential additions, as one cumsum over the whole run would do them."""
    if first:
        return np.cumsum(values)
    return np.cumsum(np.concatenate(([carry], values)))[1:]


class InFlight:
    """½·dt·Σ|x_s|² (J) over samples sent at s ≤ k and not yet delivered at k.

    A sample's energy leaves at its first delivered copy's release tick; a
    lost one's at its undelayed release tick (the channel dissipates it
    then). NaN from the first sample the link never saw on (its fate is
    unknown). ``step`` takes the waves sent in the rows [first, first + rows)
    and the link's decisions for them; departures beyond the chunk wait.
    """

    def __init__(self, dt: float):
        self.dt = dt
        self.held = 0.0
        self.unseen = False
        self.leave_ticks = np.empty(0, dtype=np.int64)
        self.leave_energy = np.empty(0)

    def step(self, first: int, sent: np.ndarray, log: TickLog) -> np.ndarray:
        rows = sent.shape[0]
        energy = 0.5 * self.dt * np.sum(np.square(sent), axis=1)
        change = energy.copy()
        release = log.first_release()
        leaves = np.where(release >= 0, release, log.undelayed)
        seen = leaves >= 0
        ticks = np.concatenate((self.leave_ticks, leaves[seen]))
        values = np.concatenate((self.leave_energy, -energy[seen]))
        now = ticks < first + rows
        np.add.at(change, ticks[now] - first, values[now])
        self.leave_ticks, self.leave_energy = ticks[~now], values[~now]
        held = running_sum(self.held, change, first == 0)
        if rows:
            self.held = float(held[-1])
        if self.unseen:
            held[:] = np.nan
        elif not seen.all():
            held[int(np.argmin(seen)) :] = np.nan
            self.unseen = True
        return held


class RunningSum:
    """``factor · cumsum(values)`` over the whole run, chunk after chunk."""

    def __init__(self, factor: float):
        self.factor, self.carry, self.first = factor, 0.0, True

    def step(self, values: np.ndarray) -> np.ndarray:
        total = running_sum(self.carry, values, self.first)
        if values.size:
            self.carry, self.first = float(total[-1]), False
        return self.factor * total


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
