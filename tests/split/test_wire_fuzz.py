"""Fuzzing the frame decoders: no exception escapes, every frame is either
accepted or rejected with a counted reason (>= 10^5 random and mutated frames)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wavebed.core.run_id import run_id_from_name
from wavebed.split.protocol import wire, wire_block
from wavebed.split.protocol.wire import Channel, Frame

RUN = run_id_from_name("fuzz")  # any u64 serves as the session id


def _valid(rng: np.random.Generator) -> bytes:
    width = int(rng.integers(0, 7))
    frame = Frame(
        channel=Channel(int(rng.integers(1, 6))),
        session=RUN,
        seq=int(rng.integers(0, 1 << 40)),
        send_tick=int(rng.integers(-5, 1 << 40)),
        release_tick=int(rng.integers(-1, 1 << 40)),
        payload=rng.normal(size=width),
    )
    return wire.encode(frame)


def _mutate(data: bytes, rng: np.random.Generator) -> bytes:
    raw = bytearray(data)
    kind = int(rng.integers(0, 5))
    if kind == 0 and raw:  # flip random bytes
        for i in rng.integers(0, len(raw), size=int(rng.integers(1, 4))):
            raw[i] = int(rng.integers(0, 256))
    elif kind == 1:  # truncate
        raw = raw[: int(rng.integers(0, len(raw) + 1))]
    elif kind == 2:  # extend with junk
        raw += rng.integers(0, 256, size=int(rng.integers(1, 40))).astype(np.uint8).tobytes()
    elif kind == 3 and len(raw) >= wire.HEADER_SIZE + 8:  # a NaN or inf in the payload
        raw[wire.HEADER_SIZE : wire.HEADER_SIZE + 8] = np.float64(
            [np.nan, np.inf, -np.inf][int(rng.integers(0, 3))]
        ).tobytes()
    else:  # pure noise
        raw = bytearray(rng.integers(0, 256, size=int(rng.integers(0, 120))).astype(np.uint8))
    return bytes(raw)


def _reserved_zeroed(data: bytes) -> bytes:
    raw = bytearray(data)
    raw[6:8], raw[12:16] = b"\0" * 2, b"\0" * 4  # wire.py: reserved u16 and u32
    return bytes(raw)


def _check_one(data: bytes) -> tuple[list[Frame], wire.RejectCounter]:
    rejects = wire.RejectCounter()
    frames = wire.decode_batch(data, RUN, None, rejects)
    assert all(np.isfinite(f.payload).all() and f.session == RUN for f in frames)
    # nothing vanishes: the message yields frames, or at least one counted rejection
    assert len(frames) + rejects.total >= 1
    try:
        frame = wire.decode(data, RUN)
    except wire.FrameRejected as err:
        assert err.reason in set(wire.Reason)
    else:  # accepted only if it is exactly a frame (reserved bytes are ignored)
        assert wire.encode(frame) == _reserved_zeroed(data)
    parts = wire_block.split_message(data, RUN)  # the fast path never raises either
    if parts is not None:
        controls, block = parts
        assert all(f.payload.size == 0 for f in controls)
        assert np.isfinite(block["payload"]).all() if block.size else True
    return frames, rejects


@pytest.mark.slow
def test_one_hundred_thousand_random_and_mutated_frames():
    rng = np.random.default_rng(20261214)
    accepted = 0
    for _ in range(100_000):
        data = _valid(rng)
        if rng.random() < 0.8:
            _check_one(_mutate(data, rng))
        else:  # an intact frame is accepted, alone, with nothing rejected
            frames, rejects = _check_one(data)
            assert len(frames) == 1 and rejects.total == 0
            accepted += 1
    assert accepted > 15_000


@pytest.mark.slow
@settings(max_examples=3000, deadline=None)
@given(st.binary(min_size=0, max_size=200))
def test_arbitrary_bytes_never_raise(data):
    _check_one(data)
