"""Delay models T(t): the one-way delay seen by a receiver at time t (s).

The delay is a function of the *receive* time, as in the paper: the value
available at the receiver at time t was sent at t − T(t). Each model gives
T at a time (``model(t)``), over an array of times (``model.over(ts)``), and
the bounds the theorems need: ``max_delay`` (T_Mi) and ``max_rate``
(the bound T̄_i of (19) on Ṫ_i).
"""

from __future__ import annotations

import bisect
import csv
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from wavebed.core.scenario import DelayConfig
from wavebed.core.schema import ScenarioError
from wavebed.core.text_files import DATA_MAX_BYTES, read_text


class DelayModel(Protocol):
    """T(t) in seconds, with its bounds."""

    @property
    def max_delay(self) -> float: ...

    @property
    def min_delay(self) -> float: ...

    @property
    def max_rate(self) -> float: ...

    def __call__(self, t: float) -> float: ...

    def over(self, ts: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class ConstantDelay:
    """T(t) = value (Section III)."""

    value: float

    @property
    def max_delay(self) -> float:
        return self.value

    @property
    def min_delay(self) -> float:
        return self.value

    @property
    def max_rate(self) -> float:
        return 0.0

    def __call__(self, t: float) -> float:
        return self.value

    def over(self, ts: np.ndarray) -> np.ndarray:
        return np.full(np.shape(ts), self.value)


@dataclass(frozen=True)
class SinusoidDelay:
    """T(t) = offset + amplitude·sin(2π·frequency·t + phase); eqs. (37), (38).

    ``amplitude`` may be negative (the paper's T2 in (37) is 0.15 − 0.10 sin).
    """

    offset: float
    amplitude: float
    frequency: float
    phase: float = 0.0

    @property
    def omega(self) -> float:
        return 2.0 * math.pi * self.frequency

    @property
    def max_delay(self) -> float:
        return self.offset + abs(self.amplitude)

    @property
    def min_delay(self) -> float:
        return self.offset - abs(self.amplitude)

    @property
    def max_rate(self) -> float:
        return abs(self.amplitude) * self.omega

    def __call__(self, t: float) -> float:
        return self.offset + self.amplitude * math.sin(self.omega * t + self.phase)

    def over(self, ts: np.ndarray) -> np.ndarray:
        return self.offset + self.amplitude * np.sin(self.omega * np.asarray(ts) + self.phase)


MAX_TRACE_DELAY = 10.0  # s: a recorded delay above it is taken for milliseconds, refused


class TraceDelay:
    """Piecewise-linear T(t) through recorded (t, delay) points.

    Before the first point the first delay holds; after the last, the last
    delay holds, or with ``loop`` the trace repeats with period t_last.
    """

    def __init__(self, times: list[float], delays: list[float], loop: bool = False):
        if len(times) < 1 or len(times) != len(delays):
            raise ScenarioError("delay trace: needs at least one (t, delay) row")
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ScenarioError("delay trace: times must increase strictly")
        if not all(math.isfinite(x) for x in (*times, *delays)):
            raise ScenarioError("delay trace: times and delays must be finite numbers")
        if min(delays) < 0:
            raise ScenarioError("delay trace: delays must be >= 0 s")
        if loop and times[-1] <= 0:
            raise ScenarioError("delay trace: a looped trace needs a last time > 0")
        self.times, self.delays, self.loop = list(times), list(delays), loop
        self.max_delay, self.min_delay = max(delays), min(delays)
        slopes = [
            (d1 - d0) / (t1 - t0)
            for t0, t1, d0, d1 in zip(times, times[1:], delays, delays[1:], strict=False)
        ]
        # A looped trace jumps from the last delay back to the first at each
        # wrap; a jump up is an unbounded rate (it breaks (19)).
        wraps_up = loop and delays[0] > delays[-1]
        self.max_rate = math.inf if wraps_up else max([0.0, *slopes])

    @classmethod
    def from_csv(cls, path: str | Path, loop: bool = False, key: str = "delay trace") -> TraceDelay:
        """Read ``t,delay`` rows (seconds); a header row is skipped. ``key`` names the
        file in messages (``delay.T1.file``); the file is read bounded
        (:func:`wavebed.core.text_files.read_text`)."""
        where = f"{key} {path}"
        text = read_text(path, DATA_MAX_BYTES, where)
        try:
            rows = [r for r in csv.reader(text.splitlines()) if r and not _comment(r[0])]
        except csv.Error as err:  # e.g. a field beyond csv's size limit
            raise ScenarioError(f"{where}: not a CSV of 't,delay' rows ({err})") from None
        if rows and not _is_number(rows[0][0]):
            _check_header(where, rows[0])
            rows = rows[1:]
        if any(len(r) != 2 for r in rows):
            raise ScenarioError(f"{where}: every row must be 't,delay'")
        try:
            times = [float(r[0]) for r in rows]
            delays = [float(r[1]) for r in rows]
        except ValueError:
            raise ScenarioError(f"{where}: every row must be 't,delay'") from None
        if delays and MAX_TRACE_DELAY < max(delays) < math.inf:
            raise ScenarioError(
                f"{where}: a delay of {max(delays):g} s; the rows are 't,delay' in "
                "seconds: is this trace in milliseconds? (divide by 1000)"
            )
        try:
            return cls(times, delays, loop)
        except ScenarioError as err:  # name the file, not only "delay trace"
            raise ScenarioError(str(err).replace("delay trace", where, 1)) from None

    def __call__(self, t: float) -> float:
        if self.loop:
            t = math.fmod(t, self.times[-1])
        i = bisect.bisect_right(self.times, t)
        if i == 0:
            return self.delays[0]
        if i == len(self.times):
            return self.delays[-1]
        t0, t1 = self.times[i - 1], self.times[i]
        d0, d1 = self.delays[i - 1], self.delays[i]
        return d0 + (d1 - d0) * (t - t0) / (t1 - t0)

    def over(self, ts: np.ndarray) -> np.ndarray:
        return np.array([self(float(t)) for t in np.asarray(ts).ravel()]).reshape(np.shape(ts))


SECONDS = {"s", "sec", "secs", "second", "seconds"}
OTHER_TIME_UNITS = {"ms", "msec", "msecs", "millis", "millisecond", "milliseconds", "us", "µs"}
OTHER_TIME_UNITS |= {"usec", "microsecond", "microseconds", "ns", "min", "minute", "minutes", "h"}


def _check_header(where: str, header: list[str]) -> None:
    """Refuse a header that names a time unit other than seconds for either column.

    A cell's unit is its bracketed part (``delay [ms]``, ``t(ms)``), else its last
    word after ``_``, ``-`` or a space (``delay_ms``), else the cell (``ms``);
    a cell without a unit (``t``, ``delay``) or in seconds (``delay_s``) passes, and a
    bracketed unit must be seconds."""
    for column, cell in zip(("time", "delay"), header, strict=False):
        unit, bracketed = _unit_in(cell)
        if unit in OTHER_TIME_UNITS or (bracketed and unit not in SECONDS):
            raise ScenarioError(
                f"{where}: the header names {cell.strip()!r} ({unit}); the {column} "
                "column must be in seconds (convert the trace: rows are 't,delay' in s)"
            )


def _unit_in(cell: str) -> tuple[str, bool]:
    """The unit a header cell names, and whether it was in brackets."""
    text = cell.strip().lower()
    bracket = re.search(r"[\[(]\s*([^\])]*?)\s*[\])]", text)
    if bracket:
        return bracket.group(1), True
    return re.split(r"[_\-\s]+", text)[-1], False


def _comment(cell: str) -> bool:
    return cell.lstrip().startswith("#")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


CHANNELS = ("T1", "T2")  # T1: robot → controller, T2: controller → robot

# The paper's time-varying delays, Section V.
PAPER_PRESETS = {
    # (37): T1 = 0.15 + 0.10 sin(2π/3 t), T2 = 0.15 − 0.10 sin(2π/3 t)
    ("paper37", "T1"): SinusoidDelay(0.15, 0.10, 1.0 / 3.0),
    ("paper37", "T2"): SinusoidDelay(0.15, -0.10, 1.0 / 3.0),
    # (38): T1 = 0.15 + 0.10 sin(5π/3 t), T2 = 0.23 − 0.19 sin(5π/3 t)
    ("paper38", "T1"): SinusoidDelay(0.15, 0.10, 5.0 / 6.0),
    ("paper38", "T2"): SinusoidDelay(0.23, -0.19, 5.0 / 6.0),
}


class RandomDelay:
    """Seeded random T(t): linear between knots every h s, each knot uniform in
    offset ± amplitude, keyed by (seed, channel, knot index). The spacing is
    h = max(interval, 2·|amplitude|/rate), so |Ṫ| ≤ rate < 1: causal."""

    def __init__(
        self, offset: float, amplitude: float, interval: float, rate: float, seed: int, channel: str
    ):
        from netem.impairments import CHANNEL_CODE, uniform

        self.offset, self.amplitude = offset, abs(amplitude)
        self.h = max(interval, 2 * self.amplitude / rate) if rate > 0 else math.inf
        self.max_delay, self.min_delay = offset + self.amplitude, offset - self.amplitude
        self.max_rate = 2 * self.amplitude / self.h if math.isfinite(self.h) else 0.0
        self._uniform = lambda i: uniform(seed, CHANNEL_CODE[channel], i, 7)

    def knot(self, i: int) -> float:
        return self.offset + self.amplitude * (2.0 * self._uniform(i) - 1.0)

    def __call__(self, t: float) -> float:
        if not math.isfinite(self.h):
            return self.offset
        x = max(t, 0.0) / self.h
        i = int(x)
        return self.knot(i) + (self.knot(i + 1) - self.knot(i)) * (x - i)

    def over(self, ts: np.ndarray) -> np.ndarray:
        return np.array([self(float(t)) for t in np.asarray(ts).ravel()]).reshape(np.shape(ts))


def scenario_delay(scenario, channel: str) -> DelayModel:
    """The delay model of a scenario's channel "T1" or "T2" (seeded), bounded by the run."""
    model = make_delay(getattr(scenario.delay, channel), channel, scenario.seed)
    check_within_run(model, scenario.t_end, f"delay.{channel}")
    return model


def check_within_run(model: DelayModel, t_end: float, key: str) -> None:
    """Refuse a delay that reaches t_end (ScenarioError naming ``key``).

    A sample delayed that long cannot arrive within the run, and its release
    tick (``netem.release``) takes T/dt steps to find: a constant 1e6 s at
    dt = 1 ms, 1e9 steps, hung a 0.5 s run. So every value of T(t) must stay
    below t_end (docs/ARCHITECTURE.md "Time and delay"); the scenario file says how long the run is.
    """
    if not model.max_delay < t_end:
        raise ScenarioError(
            f"{key}: the delay must stay below t_end ({t_end:g} s) but reaches "
            f"{model.max_delay:g} s: a sample delayed that long cannot arrive within the run "
            "(lengthen t_end or shorten the delay)"
        )


def make_delay(config: DelayConfig, channel: str, seed: int = 0) -> DelayModel:
    """Build the delay model of one channel ("T1" or "T2") from its config."""
    if config.kind == "constant":
        return ConstantDelay(config.value)
    if config.kind == "sinusoid":
        return SinusoidDelay(config.offset, config.amplitude, config.frequency, config.phase)
    if config.kind == "trace":
        return TraceDelay.from_csv(config.file, config.loop, f"delay.{channel}.file")
    if config.kind == "random":
        return RandomDelay(
            config.offset, config.amplitude, config.interval, config.rate, seed, channel
        )
    return PAPER_PRESETS[(config.kind, channel)]
