"""The clock offset between a side and the proxy, measured at join (docs/ARCHITECTURE.md "Beyond one
machine").

In real time each process ticks on its own wall clock: tick k is due at
epoch + k·dt by *its* ``time.time()``. On one host the clocks are one; across
hosts they differ by an offset θ (side clock − proxy clock). The join's HELLO
and START carry an NTP-style exchange: the side stamps its HELLO with t1
(side clock), the proxy notes t2 when that HELLO arrives and t3 when it sends
START (proxy clock), and the side notes t4 when START arrives. Then

    θ = ((t1 − t2) + (t4 − t3)) / 2,    round trip δ = (t4 − t1) − (t3 − t2),

and the true offset lies within θ ± δ/2 whatever the asymmetry of the path.

Why an offset below the margin is harmless: the proxy forwards a sample
``margin`` s before its release tick by the proxy's clock, and the receiver
releases it at its own tick. A receiver whose clock is ahead by θ reaches that
tick θ s earlier, so a sample arrives in time while θ + transit < margin; a
receiver behind gets it earlier still (its buffer holds it). Above the margin
the samples arrive after their tick: counted as ``packets_late`` and replaced
by the loss policy, so the run goes on but is no longer the virtual-time run.
The rule here warns that the offset exceeds the margin when it does even at
the best (|θ| − δ/2 > margin), and that it leaves less than half the margin
when it may (|θ| + δ/2 > margin/2: offset plus its uncertainty, the jitter of
the exchange). The first exchange is made at join (the START answers the
side's last HELLO).

During the run (real time; :class:`RunOffsets`): the side puts a CLOCK
request [t1] on its tick's message every REQUEST_PERIOD_S, the proxy answers
the latest one in its next HEARTBEAT (HEARTBEAT | CLOCK, [t1, t2, t3]), and the
side keeps, of the last WINDOW exchanges, the one with the smallest round trip
(the usual NTP filter) as its estimate. Its clock there is the one its ticks
run on: the epoch mapped onto ``time.perf_counter()``, as
:class:`wavebed.split.realtime.clock.TickClock` does, so the estimate is the offset of
its tick schedule from the proxy's. The margin rule applies to every estimate;
a warning is said once, and only when it is worse than the one said at join.

``--clock-offset-ms`` (a test option of the side nodes) makes a side's clock
read ``time.time() + offset``: its HELLO and START stamps and its epoch.
``--clock-drift-ppm`` (a test option too) makes its clock gain PPM µs a second
from tick 0 on, in its run-time stamps only: its ticks keep the offset of the
join (TickClock maps the epoch once), so it shows the measurement following a
drift and the warning, not the late packets (the constant offset does those).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from wavebed.split.protocol import wire
from wavebed.split.protocol.wire import Channel, Flag, Frame

REQUEST_PERIOD_S = 0.1  # real time: a side asks the proxy's clock this often
WINDOW = 8  # exchanges the filter keeps (the smallest round trip of them is the estimate)
ANSWER_WIDTH = 3  # [t1, t2, t3] in the proxy's HEARTBEAT | CLOCK
PENDING = 64  # requests a side remembers (6.4 s): a slow answer is still an answer


def side_now(offset_s: float) -> float:
    """This side's wall clock (s): the real one, shifted by an injected test offset."""
    return time.time() + offset_s


def proxy_receipt(hello: dict[str, Any]) -> tuple[float, float] | None:
    """(t1, t2) of one HELLO: its stamp, and the proxy's clock now; None if unstamped."""
    t1 = hello.get("t1")
    if not isinstance(t1, (int, float)) or isinstance(t1, bool):
        return None
    return float(t1), time.time()


def start_fields(stamps: tuple[float, float] | None) -> dict[str, Any]:
    """The START's ``clock`` field, [t1, t2, t3] (t3: now), if the HELLO had a stamp."""
    return {} if stamps is None else {"clock": [*stamps, time.time()]}


def estimate(t1: float, t2: float, t3: float, t4: float) -> tuple[float, float]:
    """(offset θ, round trip δ), s, from the four stamps (module doc)."""
    return ((t1 - t2) + (t4 - t3)) / 2, (t4 - t1) - (t3 - t2)


def severity(offset: float, error: float, margin: float) -> int:
    """2: above the margin even at the best; 1: less than half of it left; else 0."""
    if abs(offset) - error > margin:
        return 2
    return 1 if abs(offset) + error > margin / 2 else 0


def assess(offset: float, round_trip: float, margin: float) -> dict[str, Any]:
    """The report of one exchange; ``warning`` is a line to print, or None."""
    error = max(round_trip, 0.0) / 2
    warning = None
    level = severity(offset, error, margin)
    if level == 2:  # above the margin even at the best
        warning = (
            f"clock offset {1e3 * offset:+.2f} ms (±{1e3 * error:.2f}) to the netem proxy "
            f"exceeds the playout margin {1e3 * margin:.2f} ms: samples will arrive after "
            "their tick and be counted late; synchronise the clocks (chrony, PTP) or raise "
            "--margin"
        )
    elif level == 1:  # may be: less than half the margin left
        warning = (
            f"clock offset {1e3 * offset:+.2f} ms (±{1e3 * error:.2f}) to the netem proxy "
            f"leaves less than half of the playout margin {1e3 * margin:.2f} ms; late "
            "samples are likely on a busy network"
        )
    return {
        "offset_ms": 1e3 * offset,
        "round_trip_ms": 1e3 * round_trip,
        "uncertainty_ms": 1e3 * error,
        "margin_ms": 1e3 * margin,
        "warning": warning,
    }


def at_start(start, reply: dict[str, Any], offset_s: float, log: Callable[[str], None]):
    """``start`` with this side's epoch (its clock's view of the proxy's) and the
    measured offset (``start.clock_offset``); the warning, if any, is logged."""
    t4 = side_now(offset_s)
    stamps = reply.get("clock")
    report = None
    if isinstance(stamps, list) and len(stamps) == 3:
        t1, t2, t3 = (float(t) for t in stamps)
        theta, delta = estimate(t1, t2, t3, t4)
        report = assess(theta, delta, start.margin)
        if report["warning"]:
            log(f"warning: {report['warning']}")
    if offset_s:
        report = {**(report or {}), "injected_ms": 1e3 * offset_s}
    # tick 0 is due when this side's clock reads the epoch
    return dataclasses.replace(start, epoch=start.epoch - offset_s, clock_offset=report)


# -- during the run (real time) ------------------------------------------------
def answer(heartbeat: Frame, request: tuple[float, float]) -> bytes:
    """The proxy's HEARTBEAT carrying the answer [t1, t2, t3] (t3: now) to a request."""
    payload = np.array([*request, time.time()])
    return wire.encode(
        dataclasses.replace(heartbeat, flags=heartbeat.flags | Flag.CLOCK, payload=payload)
    )


def request_receipt(frame: Frame) -> tuple[float, float] | None:
    """(t1, t2) of a side's CLOCK request (t2: the proxy's clock now); None if malformed."""
    if frame.flags != Flag.CLOCK or frame.payload.size != 1:
        return None
    return float(frame.payload[0]), time.time()


class RunOffsets:
    """A side's clock offset to the proxy, measured again and again during the run.

    Ports: ``request()`` the bytes of a CLOCK request when one is due (b"" else),
    to ride on the tick's message; ``answer(payload)`` takes [t1, t2, t3] from a
    HEARTBEAT (False: it answers no request of this side); ``report()``.
    """

    def __init__(self, start, offset_s: float, drift: float, log: Callable[[str], None]):
        wall, perf = time.time(), time.perf_counter()
        self.zero = perf + (start.epoch - wall)  # perf_counter of tick 0, as TickClock maps it
        self.proxy_epoch = start.epoch + offset_s  # tick 0 by this side's clock
        self.drift = drift  # test option: s this clock gains a second from tick 0
        self.margin, self.session, self.log = start.margin, start.session, log
        joined = start.clock_offset or {}
        offset, error = (1e-3 * joined.get(f"{key}_ms", 0.0) for key in ("offset", "uncertainty"))
        self.said = severity(offset, error, self.margin)  # the warning of the join, if any
        self.asked: deque[float] = deque(maxlen=PENDING)  # t1 of requests not yet answered
        self.window: deque[tuple[float, float]] = deque(maxlen=WINDOW)  # (δ, θ)
        self.next_request = perf
        self.count = 0  # exchanges answered
        self.low, self.high, self.last = math.inf, -math.inf, (0.0, 0.0)  # filtered θ; (θ, δ)
        self.squares = 0.0  # Σ (raw θ − filtered θ)²: the jitter
        self.warning: str | None = None

    def now(self) -> float:
        """This side's clock (s): its tick clock read in the proxy's epoch terms."""
        perf = time.perf_counter()
        since = perf - self.zero  # s since tick 0
        return self.proxy_epoch + since + self.drift * max(since, 0.0)

    def request(self) -> bytes:
        """A CLOCK request [t1] if one is due, else b""."""
        perf = time.perf_counter()
        if perf < self.next_request:
            return b""
        self.next_request = perf + REQUEST_PERIOD_S
        t1 = self.now()
        self.asked.append(t1)
        frame = Frame(
            channel=Channel.CONTROL,
            flags=Flag.CLOCK,
            session=self.session,
            seq=0,
            send_tick=-1,
            payload=np.array([t1]),
        )
        return wire.encode(frame)

    def answer(self, payload: np.ndarray) -> bool:
        """One answer [t1, t2, t3]; the filter and the margin rule applied."""
        t4 = self.now()
        t1, t2, t3 = (float(t) for t in payload)
        if t1 not in self.asked:
            return False
        self.asked.remove(t1)
        theta, delta = estimate(t1, t2, t3, t4)
        self.window.append((delta, theta))
        best_delta, best_theta = min(self.window)
        self.count += 1
        self.low, self.high = min(self.low, best_theta), max(self.high, best_theta)
        self.last = (best_theta, best_delta)
        self.squares += (theta - best_theta) ** 2
        report = assess(best_theta, best_delta, self.margin)
        level = severity(best_theta, max(best_delta, 0.0) / 2, self.margin)
        if level > self.said:
            self.said, self.warning = level, report["warning"]
            self.log(f"warning: during the run (at {t4 - self.proxy_epoch:.2f} s): {self.warning}")
        return True

    def report(self) -> dict[str, Any]:
        """``exchanges`` and, if any, the filtered offsets' min, max and last (ms),
        the last round trip and uncertainty, the jitter (RMS of the raw offsets
        about the filtered one) and the warning said during the run."""
        out: dict[str, Any] = {"exchanges": self.count, "warning": self.warning}
        if self.count:
            last, delta = self.last
            out |= {
                "offset_min_ms": 1e3 * self.low,
                "offset_max_ms": 1e3 * self.high,
                "offset_last_ms": 1e3 * last,
                "round_trip_ms": 1e3 * delta,
                "uncertainty_ms": 1e3 * max(delta, 0.0) / 2,
                "jitter_ms": 1e3 * math.sqrt(self.squares / self.count),
            }
        if self.drift:
            out["injected_drift_ppm"] = 1e6 * self.drift
        return out
