"""One-way transport latency, Zenoh vs raw UDP, on loopback
(docs/decisions/0007-zenoh-and-the-wire-format.md).

    python bench/transport_latency.py [--count 5000] [--quick] [--out PATH]

What is measured: this process (ping) publishes a wire frame (wire.encode,
6 float64, 96 bytes, encoded beforehand) and waits for it to come back from
an echo in a second, spawned OS process, which republishes the bytes it
receives unchanged. The round-trip time RTT is timed with perf_counter_ns
from just before publish to just after recv returns; one-way latency is
RTT/2 (µs). Nothing else runs in the loop: one message in flight at a time.

Backends (key expressions from wavebed.split.session.keys.key, ports picked free):

- ``zenoh``: ZenohTransport peers over tcp/127.0.0.1 (ping listens, echo
  connects), low latency on, both sides blocking ``recv()``.
- ``zenoh_poll``: the same, but both sides ``recv(timeout)`` (try_recv and
  short sleeps), the call a node makes that must not hang.
- ``zenoh_spin``: ``recv()`` that first polls for 200 µs, yielding the CPU
  (``spin_s``; off by default: it collapses when the cores are busy).
- ``udp``: UdpTransport sockets on 127.0.0.1, ``recv(timeout)`` (a socket
  timeout: no polling).

The first ``--warmup`` round trips are not recorded. ``--busy N`` runs N
CPU-bound processes meanwhile (the split modes put three busy processes on
few cores). Writes JSON (default ``bench/results/transport_latency.json``)
and prints a table.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import sys
import threading
import time
from datetime import UTC, datetime
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np

from wavebed.core.run_id import run_id_from_name
from wavebed.split.protocol.wire import Channel, Flag, Frame, encode
from wavebed.split.session.keys import key
from wavebed.transport.base import Transport, TransportClosed, free_port
from wavebed.transport.udp_transport import UdpTransport
from wavebed.transport.zenoh_transport import ZenohTransport

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "bench" / "results" / "transport_latency.json"
BACKENDS = ("zenoh", "zenoh_poll", "zenoh_spin", "udp")
SPIN_S = 200e-6  # zenoh_spin's spin_s, s
RUN = run_id_from_name("bench-transport-latency")
PING = key(RUN, "bench", "ping")
PONG = key(RUN, "bench", "pong")
STOP = b"stop"
RECV_TIMEOUT_S = 2.0  # a round trip slower than this counts as lost
HANDSHAKE_S = 30.0  # the echo process must answer within this
Spec = dict[str, Any]
RECV_KIND = {
    "zenoh": "block",
    "zenoh_poll": "sleep-poll",
    "zenoh_spin": "spin, block",
    "udp": "socket timeout",
}


def make_spec(backend: str) -> Spec:
    """Ports for one backend run: Zenoh tcp endpoint, or the two UDP ports."""
    if backend.startswith("zenoh"):
        return {"backend": backend, "endpoint": f"tcp/127.0.0.1:{free_port('tcp')}"}
    return {"backend": backend, "ping_port": free_port("udp"), "pong_port": free_port("udp")}


def open_transport(spec: Spec, side: str) -> Transport:
    """The transport of ``side`` ("ping" or "echo") for this spec."""
    if spec["backend"].startswith("zenoh"):
        endpoint = [spec["endpoint"]]
        spin_s = SPIN_S if spec["backend"] == "zenoh_spin" else 0.0
        if side == "ping":
            return ZenohTransport(endpoint, [], spin_s=spin_s)
        return ZenohTransport([], endpoint, spin_s=spin_s)
    ping = ("127.0.0.1", spec["ping_port"])
    pong = ("127.0.0.1", spec["pong_port"])
    if side == "ping":
        return UdpTransport({PING: ping}, {PONG: pong})
    return UdpTransport({PONG: pong}, {PING: ping})


def recv_timeout(spec: Spec) -> float | None:
    """None (wait until a message) for ``zenoh*``, a timeout for the others."""
    return RECV_TIMEOUT_S if spec["backend"] in ("zenoh_poll", "udp") else None


def watchdog(transport: Transport, seconds: float) -> threading.Timer:
    """Close ``transport`` after ``seconds``: a blocked recv() then raises, never hangs."""
    timer = threading.Timer(seconds, transport.close)
    timer.daemon = True
    timer.start()
    return timer


def echo(spec: Spec, max_s: float) -> None:
    """The echo process: republish every PING message on PONG until STOP."""
    with open_transport(spec, "echo") as transport:
        timer = watchdog(transport, max_s)
        subscription = transport.subscribe(PING)
        timeout = recv_timeout(spec) and max_s
        try:
            while (data := subscription.recv(timeout)) not in (None, STOP):
                transport.publish(PONG, data)
        except TransportClosed:
            pass
        timer.cancel()


def burn(stop: Any) -> None:
    """A busy process: spin until ``stop`` (an Event) is set."""
    while not stop.is_set():
        sum(range(1000))


def start_busy(n: int) -> tuple[Any, list[Any]]:
    """``n`` burn processes and the Event that stops them."""
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    procs = [ctx.Process(target=burn, args=(stop,), daemon=True) for _ in range(n)]
    for proc in procs:
        proc.start()
    return stop, procs


def stop_busy(stop: Any, procs: list[Any]) -> None:
    stop.set()
    for proc in procs:
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.terminate()


def frames(count: int, width: int) -> list[bytes]:
    """``count`` encoded frames of ``width`` floats, seq 0..count-1."""
    payload = np.linspace(-1.0, 1.0, width)
    return [
        encode(Frame(channel=Channel.ROBOT_OUT, session=RUN, seq=i, send_tick=i, payload=payload))
        for i in range(count)
    ]


def handshake(transport: Transport, subscription: Any) -> None:
    """Ping frames (a HEARTBEAT) until one comes back, then drain the extra echoes."""
    hello = encode(
        Frame(channel=Channel.CONTROL, flags=Flag.HEARTBEAT, session=RUN, seq=0, send_tick=0)
    )
    deadline = time.monotonic() + HANDSHAKE_S
    while subscription.recv(0.05) != hello:
        if time.monotonic() > deadline:
            raise TimeoutError(f"no echo within {HANDSHAKE_S} s")
        transport.publish(PING, hello)
    while subscription.recv(0.2) is not None:
        pass


def round_trips(transport: Transport, subscription: Any, messages: list[bytes], spec: Spec):
    """RTT in ns per message (None where lost) and the count of stray replies."""
    timeout = recv_timeout(spec)
    rtts: list[int | None] = []
    stray = 0
    clock = time.perf_counter_ns
    for message in messages:
        start = clock()
        transport.publish(PING, message)
        reply = subscription.recv(timeout)
        while reply is not None and reply != message:  # a late reply to an earlier ping
            stray += 1
            reply = subscription.recv(timeout)
        rtts.append(clock() - start if reply is not None else None)
    return rtts, stray


def stats_us(ns: np.ndarray) -> dict[str, float]:
    """p50/p90/p99/max/mean of durations given in ns, in µs."""
    us = ns / 1e3
    return {
        "p50": float(np.percentile(us, 50)),
        "p90": float(np.percentile(us, 90)),
        "p99": float(np.percentile(us, 99)),
        "max": float(us.max()),
        "mean": float(us.mean()),
    }


def measure(backend: str, count: int, warmup: int, width: int) -> dict[str, Any]:
    """One backend: spawn the echo, time ``count`` round trips, summarise."""
    spec = make_spec(backend)
    max_s = HANDSHAKE_S + (warmup + count) * RECV_TIMEOUT_S
    process = mp.get_context("spawn").Process(target=echo, args=(spec, max_s), daemon=True)
    process.start()
    messages = frames(warmup + count, width)
    try:
        with open_transport(spec, "ping") as transport:
            timer = watchdog(transport, max_s)
            subscription = transport.subscribe(PONG)
            handshake(transport, subscription)
            rtts, stray = round_trips(transport, subscription, messages, spec)
            transport.publish(PING, STOP)
            timer.cancel()
    finally:
        process.join(timeout=10.0)
        if process.is_alive():
            process.terminate()
            process.join()
    kept = np.array([r for r in rtts[warmup:] if r is not None], dtype=float)
    if kept.size == 0:
        raise RuntimeError(f"{backend}: every round trip was lost")
    return {
        "recv": RECV_KIND[backend],
        "samples": int(kept.size),
        "lost": sum(r is None for r in rtts[warmup:]),
        "stray": stray,
        "message_bytes": len(messages[0]),
        "one_way_us": stats_us(kept / 2),
        "rtt_us": stats_us(kept),
    }


def environment(count: int, warmup: int, busy: int) -> dict[str, Any]:
    """What the numbers depend on: versions, machine, run size."""
    return {
        "count": count,
        "warmup": warmup,
        "busy_processes": busy,
        "python": platform.python_version(),
        "eclipse_zenoh": version("eclipse-zenoh"),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "measured": "one-way = RTT/2 via an echo in a second process, loopback, µs",
    }


def table(results: dict[str, dict[str, Any]]) -> str:
    """The results as a plain-text table (µs)."""
    head = f"{'backend':<13}{'recv':<17}{'n':>6}{'p50':>9}{'p90':>9}{'p99':>9}{'max':>10}"
    lines = [f"one-way latency, µs (RTT/2)\n{head}"]
    for name, r in results.items():
        s = r["one_way_us"]
        lines.append(
            f"{name:<13}{r['recv']:<17}{r['samples']:>6}"
            f"{s['p50']:>9.1f}{s['p90']:>9.1f}{s['p99']:>9.1f}{s['max']:>10.1f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=5000, help="recorded round trips")
    parser.add_argument("--warmup", type=int, default=200, help="unrecorded first round trips")
    parser.add_argument("--quick", action="store_true", help="300 round trips, 30 warm-up")
    parser.add_argument("--width", type=int, default=6, help="float64 values per frame")
    parser.add_argument("--backends", default=",".join(BACKENDS), help="comma-separated")
    parser.add_argument("--busy", type=int, default=0, help="CPU-bound processes meanwhile")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="JSON output file")
    args = parser.parse_args(argv)
    count, warmup = (300, 30) if args.quick else (args.count, args.warmup)
    backends = [b for b in args.backends.split(",") if b]
    unknown = set(backends) - set(BACKENDS)
    if unknown:
        parser.error(f"unknown backends {sorted(unknown)}; choose from {BACKENDS}")
    stop, busy = start_busy(args.busy)
    try:
        results = {b: measure(b, count, warmup, args.width) for b in backends}
    finally:
        stop_busy(stop, busy)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    report = {"environment": environment(count, warmup, args.busy), "backends": results}
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(table(results))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
