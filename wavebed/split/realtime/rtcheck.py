"""``wavebed rtcheck``: this machine's timer jitter, and what a live run can expect.

Two measurements, one after the other, for ``seconds`` each:

- the own loop: the nodes' ``TickClock`` at the tick period ``dt`` (default
  1 ms), under the nodes' scheduling (wavebed.split.realtime.scheduling) and spin, doing
  no work; its lateness per tick is what a node measures (``timing`` of
  ``<role>.json``);
- ``cyclictest`` (Debian ``rt-tests``) when installed and permitted:
  ``cyclictest -m -p 80 -i <dt µs> -l <ticks> -q -h 10000``, the C baseline;
  p50/p99 come from its histogram (1 µs buckets up to 10 ms).

What a live run can expect (docs/guide/live-runs.md "Real time"): tick lateness p99 within 2× the
own loop's p99 + 100 µs (a tick's work and the transport on top of the wait),
about the same fraction of ticks within 0.5 ms, and with playout margin M
(wavebed.split.realtime.margin) a packet is late only when a stall exceeds M: the
number of such stalls in the loop's run is reported.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from typing import Any

import numpy as np

from wavebed.split.realtime.clock import TickClock, no_gc_pauses
from wavebed.split.realtime.scheduling import RealtimeOptions
from wavebed.split.realtime.tick_timing import LATE_TICK_S, timing_report

HISTOGRAM_US = 10_000  # cyclictest -h: 1 µs buckets up to 10 ms
START_AFTER_S = 0.1  # the loop's tick 0 is this long after it is set up
P99_BOUND_FACTOR, P99_BOUND_US = 2.0, 100.0  # node p99 <= 2 x loop p99 + 100 µs


def measure_loop(seconds: float, dt: float, spin: float) -> np.ndarray:
    """Lateness (s) of each of round(seconds/dt) TickClock waits, doing nothing else."""
    ticks = max(1, round(seconds / dt))
    lateness = np.zeros(ticks)  # zeros, not empty: the pages are touched before the loop
    clock = TickClock(time.time() + START_AFTER_S, dt, spin)
    with no_gc_pauses():
        for k in range(ticks):
            lateness[k] = clock.wait(k)
    return lateness


def stalls_over(lateness: np.ndarray, threshold: float) -> int:
    """Stalls longer than ``threshold`` s: runs of consecutive ticks later than it."""
    over = np.asarray(lateness) > threshold
    return int(np.sum(over[1:] & ~over[:-1]) + (over[0] if over.size else 0))


def loop_report(lateness: np.ndarray, dt: float, margin: float) -> dict[str, Any]:
    """The nodes' timing figures of the loop, its worst stall and the stalls over ``margin``."""
    return {
        **timing_report(lateness, dt),
        "worst_stall_ms": float(np.max(lateness)) * 1e3,
        "stalls_over_margin": stalls_over(lateness, margin),
    }


def cyclictest_command(seconds: float, dt: float, cpu: int | None) -> list[str]:
    interval_us = max(1, round(dt * 1e6))
    ticks = max(1, round(seconds / dt))
    cmd = ["cyclictest", "-m", "-p", "80", "-i", str(interval_us), "-l", str(ticks)]
    cmd += ["-q", "-h", str(HISTOGRAM_US)]
    return [*cmd, "-a", str(cpu)] if cpu is not None else cmd


def run_cyclictest(seconds: float, dt: float, cpu: int | None) -> dict[str, Any]:
    """Run cyclictest and parse it; ``{"ran": False, "note": why}`` if it could not."""
    cmd = cyclictest_command(seconds, dt, cpu)
    if shutil.which("cyclictest") is None:
        return {"ran": False, "note": "cyclictest not installed (Debian: apt install rt-tests)"}
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=seconds + 60)
    except subprocess.TimeoutExpired:
        return {"ran": False, "command": " ".join(cmd), "note": "timed out"}
    if done.returncode != 0:
        why = (done.stderr.strip() or done.stdout.strip() or f"exit {done.returncode}").splitlines()
        return {"ran": False, "command": " ".join(cmd), "note": why[0]}
    return {"ran": True, "command": " ".join(cmd), **parse_cyclictest(done.stdout)}


def parse_cyclictest(text: str) -> dict[str, Any]:
    """Figures of one thread's ``cyclictest -q -h N`` output (µs)."""
    histogram: dict[int, int] = {}
    for line in text.splitlines():
        if m := re.fullmatch(r"\s*(\d+)\s+(\d+)\s*", line):
            histogram[int(m[1])] = int(m[2])
    fields = {
        m[1]: int(m[2]) for m in re.finditer(r"^# ([A-Za-z ]+?):\s+(\d+)", text, re.MULTILINE)
    }
    if not histogram or "Max Latencies" not in fields:
        raise ValueError("not a cyclictest histogram (-q -h N) output")
    counts = np.zeros(max(histogram) + 1, dtype=np.int64)
    for bucket, count in histogram.items():
        counts[bucket] = count
    overflows = fields.get("Histogram Overflows", 0)
    samples = int(counts.sum()) + overflows
    cumulative = np.cumsum(counts)

    def percentile(q: float) -> float | None:
        reached = np.nonzero(cumulative >= q * samples)[0]
        return float(reached[0]) if reached.size else None  # None: beyond the histogram

    within = int(cumulative[min(len(counts) - 1, round(LATE_TICK_S * 1e6))])
    return {
        "samples": samples,
        "latency_p50_us": percentile(0.50),
        "latency_p99_us": percentile(0.99),
        "latency_max_us": float(fields["Max Latencies"]),
        "within_0.5ms_fraction": within / samples if samples else None,
        "histogram_overflows": overflows,
    }


def expectations(loop: dict[str, Any], margin: float, seconds: float) -> dict[str, Any]:
    """What a live run at this machine's jitter can expect."""
    return {
        "node_lateness_p99_bound_us": P99_BOUND_FACTOR * loop["lateness_p99_us"] + P99_BOUND_US,
        "within_0.5ms_fraction": loop["within_0.5ms_fraction"],
        "worst_stall_ms": loop["worst_stall_ms"],
        "margin_ms": margin * 1e3,
        "stalls_over_margin": loop["stalls_over_margin"],
        "stalls_over_margin_per_minute": loop["stalls_over_margin"] * 60.0 / seconds,
    }


def render(result: dict[str, Any]) -> str:
    """The human report of a :func:`rtcheck` result."""
    s, loop, ct, e = result["scheduling"], result["loop"], result["cyclictest"], result["expect"]
    slack = s.get("timer_slack_ns")
    setup = (
        f"{s['policy']} {s['priority']}, memory locked {s.get('memory_locked_kib') or 0} KiB, "
        f"timer slack {slack if slack is not None else '?'} ns, spin {s['spin_us']:.0f} µs"
    )
    lines = [
        f"wavebed rtcheck: {result['seconds']:g} s of {result['dt'] * 1e3:g} ms ticks, {setup}",
        f"  own loop (TickClock): p50 {loop['lateness_p50_us']:.0f} µs, "
        f"p99 {loop['lateness_p99_us']:.0f} µs, max {loop['lateness_max_us']:.0f} µs, "
        f"{100 * loop['within_0.5ms_fraction']:.2f} % within 0.5 ms",
    ]
    if ct["ran"]:
        p99 = ct["latency_p99_us"]
        lines.append(
            f"  cyclictest: p50 {_us(ct['latency_p50_us'])}, p99 {_us(p99)}, "
            f"max {ct['latency_max_us']:.0f} µs, "
            f"{100 * ct['within_0.5ms_fraction']:.2f} % within 0.5 ms"
        )
    else:
        lines.append(f"  cyclictest: not run ({ct['note']})")
    margin = f"{e['margin_ms']:g} ms"
    lines += [
        f"  a live run can expect: tick lateness p99 <= {e['node_lateness_p99_bound_us']:.0f} µs "
        f"(2 x the loop's + 100 µs), about {100 * e['within_0.5ms_fraction']:.2f} % of ticks "
        "within 0.5 ms;",
        f"  worst stall {e['worst_stall_ms']:.1f} ms: with margin {margin} a packet is late only "
        f"when a stall exceeds {margin} ({e['stalls_over_margin']} such stalls in "
        f"{result['seconds']:g} s here)",
    ]
    return "\n".join(lines)


def _us(value: float | None) -> str:
    return f"> {HISTOGRAM_US} µs" if value is None else f"{value:.0f} µs"


def rtcheck(
    seconds: float,
    dt: float,
    margin: float,
    scheduling: dict[str, Any],
    options: RealtimeOptions,
    cyclictest: bool = True,
) -> dict[str, Any]:
    """Measure the own loop, then cyclictest (unless not ``cyclictest``).

    ``scheduling`` is what this process has (wavebed.split.realtime.scheduling.apply_scheduling
    of ``options``); the loop spins ``options.spin``, cyclictest runs on ``options.cpu``.
    """
    load = _load()
    lateness = measure_loop(seconds, dt, options.spin)
    loop = loop_report(lateness, dt, margin)
    skipped = {"ran": False, "note": "not asked for (--no-cyclictest)"}
    return {
        "seconds": seconds,
        "dt": dt,
        "margin_s": margin,
        "load_average_at_start": load,
        "scheduling": scheduling,
        "loop": loop,
        "cyclictest": run_cyclictest(seconds, dt, options.cpu) if cyclictest else skipped,
        "expect": expectations(loop, margin, seconds),
        "load_average_at_end": _load(),
    }


def _load() -> list[float] | None:
    return list(os.getloadavg()) if hasattr(os, "getloadavg") else None
