"""Blocks of samples: many same-width frames encoded and checked at once.

Virtual-time batches (docs/ARCHITECTURE.md "The three modes") carry hundreds of samples of one width
per message. A block is exactly those frames back to back in the layout of
:mod:`wavebed.split.protocol.wire` (a numpy record per frame: the 48-byte header, then
the payload), so any decoder reads it; here it is built and validated with a
few array operations instead of one Python call per frame.

A message body is: zero or more payload-free control frames (HORIZON,
END_OF_RUN) first, then at most one block. :func:`split_message` takes it
apart; a body that is not of this form, or holds any bad frame, goes through
:func:`wavebed.split.protocol.wire.decode_batch` instead, which counts every rejection.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from wavebed.split.protocol import wire
from wavebed.split.protocol.wire import HEADER_SIZE, MAGIC, VERSION, Channel, Frame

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
            ("session", "<u8"),
            ("seq", "<u8"),
            ("send_tick", "<i8"),
            ("release_tick", "<i8"),
            ("payload", "<f8", (width,)),
        ]
    )


def encode_block(
    channel: Channel, session: int, first_tick: int, payloads: np.ndarray, max_bytes: int
) -> list[bytes]:
    """Samples sent at ticks first_tick, first_tick + 1, ... (one row each),
    seq = send tick, unstamped; split into bodies of at most ``max_bytes``."""
    rows, width = payloads.shape
    if not wire.all_finite(payloads):
        raise ValueError("payload is not finite (NaN or inf)")
    if rows == 1:  # real time's one sample a tick: the same bytes, a tenth of the cost
        head = wire.HEADER.pack(
            MAGIC, VERSION, channel, 0, 0, width, 0, session, first_tick, first_tick, wire.UNSTAMPED
        )
        return [head + payloads.astype("<f8", copy=False).tobytes()]
    block = np.zeros(rows, block_dtype(width))
    block["magic"], block["version"], block["channel"] = MAGIC, VERSION, channel
    block["count"], block["session"] = width, session
    ticks = np.arange(first_tick, first_tick + rows, dtype=np.int64)
    block["seq"], block["send_tick"], block["release_tick"] = ticks, ticks, wire.UNSTAMPED
    block["payload"] = payloads
    per_message = max(1, max_bytes // block.itemsize)
    return [block[i : i + per_message].tobytes() for i in range(0, rows, per_message)]


def block_of(frames: list[Frame], width: int) -> np.ndarray:
    """The records of already-checked sample frames, all of ``width`` floats."""
    block = np.zeros(len(frames), block_dtype(width))
    if not frames:
        return block
    block["magic"], block["version"], block["count"] = MAGIC, VERSION, width
    for name in ("channel", "flags", "session", "seq", "send_tick", "release_tick"):
        block[name] = [int(getattr(f, name)) for f in frames]
    block["payload"] = np.stack([f.payload for f in frames])
    return block


def split_message(data: bytes, expected_session: int) -> tuple[list[Frame], np.ndarray] | None:
    """(leading control frames, block of records) of a well-formed body, or
    None when the body needs the general decoder (other form, or a bad frame)."""
    view = memoryview(data)
    controls: list[Frame] = []
    offset = 0
    while len(view) - offset >= HEADER_SIZE and _count_at(view, offset) == 0:
        try:
            frame = wire.decode(bytes(view[offset : offset + HEADER_SIZE]), expected_session)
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
    return (controls, block) if _all_good(block, expected_session) else None


def width_of(block: np.ndarray) -> int:
    """Payload floats per record."""
    shape = block.dtype["payload"].shape
    return int(shape[0]) if shape else 0


def _count_at(view: memoryview, offset: int) -> int:
    return int.from_bytes(view[offset + 8 : offset + 12], "little")


def _all_good(block: np.ndarray, expected_session: int) -> bool:
    return bool(
        np.all(block["magic"] == MAGIC)
        and np.all(block["version"] == VERSION)
        and np.all(np.isin(block["channel"], _VALID_CHANNELS))
        and np.all(block["count"] == width_of(block))
        and np.all(block["session"] == expected_session)
        and np.isfinite(block["payload"]).all()
    )


def restamp(block: np.ndarray, releases: np.ndarray, channel: Channel) -> bytes:
    """The block's bytes with release ticks set and moved to ``channel`` (the proxy)."""
    out = block.copy()
    out["release_tick"] = releases
    out["channel"] = channel
    return out.tobytes()


def send_tick_chunks(block: np.ndarray, max_rows: int) -> list[np.ndarray]:
    """The block in pieces of at most ``max_rows`` records, cut only where the
    send tick changes (copies of one sample stay together), in order."""
    if block.size <= max_rows:
        return [block] if block.size else []
    sends = block["send_tick"]
    starts = np.flatnonzero(np.diff(sends)) + 1  # where a new send tick begins
    pieces, first = [], 0
    while block.size - first > max_rows:
        cuts = starts[(starts > first) & (starts <= first + max_rows)]
        cut = int(cuts[-1]) if cuts.size else first + max_rows
        pieces.append(block[first:cut])
        first = cut
    pieces.append(block[first:])
    return pieces


__all__ = [
    "block_dtype",
    "block_of",
    "encode_block",
    "restamp",
    "send_tick_chunks",
    "split_message",
    "width_of",
]
