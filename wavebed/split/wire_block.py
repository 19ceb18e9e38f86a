"""Blocks of samples: many same-width frames encoded and checked at once.

Virtual-time batches (DESIGN §4) carry hundreds of samples of one width per
message. A block is exactly those frames back to back in the layout of
:mod:`wavebed.wire` (a numpy record per frame: the 48-byte header, then the
payload), so any decoder reads it; here it is built and validated with a
few array operations instead of one Python call per frame.

A message is: zero or more payload-free control frames (HORIZON, END_OF_RUN)
first, then at most one block. :func:`split_message` takes it apart; a
message that is not of this form, or holds any bad frame, goes through
:func:`wavebed.wire.decode_batch` instead, which counts every rejection.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from wavebed.split import wire
from wavebed.split.wire import HEADER_SIZE, MAGIC, VERSION, Channel, Flag, Frame

_VALID_CHANNELS = np.array([c.value for c in Channel], dtype=np.uint8)


@lru_cache(maxsize=32)
def block_dtype(width: int) -> np.dtype:
    """The record of one frame with ``width`` payload floats (mirrors wire.HEADER)."""
    return np.dtype(
        [
            ("magic", "S2"),
            ("version", "u1"),
            ("channel", "u1"),
            ("flags", "<u2"),
            ("reserved0", "<u2"),
            ("count", "<u4"),
            ("reserved1", "<u4"),
            ("run", "<u8"),
            ("seq", "<u8"),
            ("send_tick", "<i8"),
            ("release_tick", "<i8"),
            ("payload", "<f8", (width,)),
        ]
    )


def encode_block(
    channel: Channel, run: int, first_tick: int, payloads: np.ndarray, max_bytes: int
) -> list[bytes]:
    """Samples sent at ticks first_tick, first_tick + 1, ... (one row each),
    seq = send tick, unstamped; split into messages of at most ``max_bytes``."""
    rows, width = payloads.shape
    if not np.isfinite(payloads).all():
        raise ValueError("payload is not finite (NaN or inf)")
    block = np.zeros(rows, block_dtype(width))
    block["magic"], block["version"], block["channel"] = MAGIC, VERSION, channel
    block["count"], block["run"] = width, run
    ticks = np.arange(first_tick, first_tick + rows, dtype=np.int64)
    block["seq"], block["send_tick"], block["release_tick"] = ticks, ticks, wire.UNSTAMPED
    block["payload"] = payloads
    per_message = max(1, max_bytes // block.itemsize)
    return [block[i : i + per_message].tobytes() for i in range(0, rows, per_message)]


def split_message(data: bytes, expected_run: int) -> tuple[list[Frame], np.ndarray] | None:
    """(leading control frames, block of records) of a well-formed message, or
    None when the message needs the general decoder (other form, or a bad frame)."""
    view = memoryview(data)
    controls: list[Frame] = []
    offset = 0
    while len(view) - offset >= HEADER_SIZE and _count_at(view, offset) == 0:
        try:
            frame = wire.decode(bytes(view[offset : offset + HEADER_SIZE]), expected_run)
        except wire.FrameRejected:
            return None
        controls.append(frame)
        offset += HEADER_SIZE
    rest = view[offset:]
    if not rest:
        return controls, np.zeros(0, block_dtype(0))
    if len(rest) < HEADER_SIZE:
        return None
    width = _count_at(rest, 0)
    if HEADER_SIZE + 8 * width > len(rest):  # a count this message cannot hold
        return None
    dtype = block_dtype(width)
    if len(rest) % dtype.itemsize:
        return None
    block = np.frombuffer(rest, dtype)
    return (controls, block) if _all_good(block, expected_run) else None


def _count_at(view: memoryview, offset: int) -> int:
    return int.from_bytes(view[offset + 8 : offset + 12], "little")


def _all_good(block: np.ndarray, expected_run: int) -> bool:
    width = block.dtype["payload"].shape[0] if block.dtype["payload"].shape else 0
    return bool(
        np.all(block["magic"] == MAGIC)
        and np.all(block["version"] == VERSION)
        and np.all(np.isin(block["channel"], _VALID_CHANNELS))
        and np.all(block["count"] == width)
        and np.all(block["run"] == expected_run)
        and np.isfinite(block["payload"]).all()
    )


def restamp(block: np.ndarray, releases: np.ndarray, channel: Channel) -> bytes:
    """The block's bytes with release ticks set and moved to ``channel`` (the proxy)."""
    out = block.copy()
    out["release_tick"] = releases
    out["channel"] = channel
    return out.tobytes()


def control_bytes(frames: list[Frame]) -> bytes:
    """Payload-free control frames, to put in front of a block."""
    return b"".join(wire.encode(f) for f in frames)


__all__ = ["Flag", "block_dtype", "control_bytes", "encode_block", "restamp", "split_message"]
