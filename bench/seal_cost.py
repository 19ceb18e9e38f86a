"""What authenticating every message costs: seal + open, per frame and per batch
(docs/decisions/0012-one-mac-per-message.md).

    python bench/seal_cost.py [--repeat 20000]

Times, in this one process, :meth:`wavebed.split.protocol.seal.Sealer.seal` and
:func:`wavebed.split.protocol.seal.open_message` (keyed BLAKE2b-128 over the route and
the message, constant-time compare) for the two message shapes the split
runtime sends: one 96-byte frame (real time: one sample per message) and a
virtual-time batch of as many 96-byte frames as fit in a low-latency Zenoh
message (32 KiB). Prints µs per message and per frame, best of 5 rounds
(``time.perf_counter``); nothing is written. A tiny measurement, not a bench
of the runs: the message handling around it (numpy decode, the checks,
Zenoh) is timed by bench/realtime_timing.py and bench/split_speed.py.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wavebed.split.protocol import wire_block
from wavebed.split.protocol.seal import TRAILER_SIZE, MacKey, Sealer, Sender, open_message
from wavebed.split.protocol.wire import HEADER_SIZE, Channel
from wavebed.transport.zenoh_transport import LOW_LATENCY_MAX_MESSAGE

ROUTE = "wavebed/paper_fig9/robot/in"


def per_message_us(body: bytes, repeat: int) -> tuple[float, float]:
    """(seal µs, open µs) per message, best of 5 rounds of ``repeat``."""
    key = MacKey(bytes(range(32)))
    sealer = Sealer(key, Sender.NETEM, 1)
    data = sealer.seal(ROUTE, body)
    best_seal = best_open = float("inf")
    for _ in range(5):
        began = time.perf_counter()
        for _ in range(repeat):
            sealer.seal(ROUTE, body)
        best_seal = min(best_seal, (time.perf_counter() - began) / repeat)
        began = time.perf_counter()
        for _ in range(repeat):
            open_message(key, data, lambda sender: ROUTE)
        best_open = min(best_open, (time.perf_counter() - began) / repeat)
    return best_seal * 1e6, best_open * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20_000)
    args = parser.parse_args()
    room = LOW_LATENCY_MAX_MESSAGE - TRAILER_SIZE - HEADER_SIZE
    rows = room // wire_block.block_dtype(6).itemsize
    shapes = {"one frame (real time)": 1, f"batch of {rows} frames (virtual time)": rows}
    print(f"{'message':40} {'bytes':>7} {'seal µs':>9} {'open µs':>9} {'per frame µs':>13}")
    for name, n in shapes.items():
        (body,) = wire_block.encode_block(Channel.ROBOT_OUT, 1, 0, np.zeros((n, 6)), 1 << 20)
        repeat = max(200, args.repeat // n)
        seal_us, open_us = per_message_us(body, repeat)
        size = len(body) + TRAILER_SIZE
        per_frame = (seal_us + open_us) / n
        print(f"{name:40} {size:7d} {seal_us:9.2f} {open_us:9.2f} {per_frame:13.3f}")


if __name__ == "__main__":
    main()
