"""The frames every wavebed process speaks (docs/ARCHITECTURE.md "Sessions and the wire"), wire
version 3.

A frame is a fixed 48-byte header and ``count`` float64 values, all
little-endian:

| offset | size | field        | type | meaning                                       |
|-------:|-----:|--------------|------|-----------------------------------------------|
|      0 |    2 | magic        | 2s   | ``b"WB"``                                     |
|      2 |    1 | version      | u8   | :data:`VERSION` (bumped on any layout change) |
|      3 |    1 | channel      | u8   | :class:`Channel`                              |
|      4 |    2 | flags        | u16  | :class:`Flag` bits                            |
|      6 |    2 | reserved     | u16  | zero on encode, ignored on decode             |
|      8 |    4 | count        | u32  | number of float64 values that follow          |
|     12 |    4 | reserved     | u32  | zero on encode, ignored on decode             |
|     16 |    8 | session      | u64  | the session id of the proxy's START           |
|     24 |    8 | seq          | u64  | per-channel sequence number, from 0           |
|     32 |    8 | send_tick    | i64  | tick k (time k·dt) the sample was sent at     |
|     40 |    8 | release_tick | i64  | tick the proxy releases it at; −1 unstamped   |
|     48 |  8·n | payload      | f64  | the sample (see :mod:`wavebed.core.messages`) |

The header is 48 bytes so the payload is 8-byte aligned; a 6-float sample
(position feedback, 3 joints) is a 96-byte frame. Version 2 put the random
session id at offset 16 where version 1 had the run id (a public hash of the
run name), and seals every message (:mod:`wavebed.split.protocol.seal`: an
authenticated trailer after the frames). Version 3 added the CLOCK flag and
its payloads (the clock exchange during a real-time run, docs/ARCHITECTURE.md "Beyond one machine"):
a version 2 peer is refused by the version check, never misreads them.

Channels (who sends → who receives, docs/ARCHITECTURE.md "Blocks and nodes"):

- ``ROBOT_OUT``: robot → proxy (v1, q; uplink before delay T1)
- ``CONTROLLER_IN``: proxy → controller (the same, release-stamped)
- ``CONTROLLER_OUT``: controller → proxy (z2 or yc; downlink before T2)
- ``ROBOT_IN``: proxy → robot (the same, release-stamped)
- ``CONTROL``: the proxy's own frames to a side (HEARTBEAT, ABORTED), and a
  side's CLOCK request to the proxy.

Decoding checks, in this order, and rejects with the first failing reason
(:class:`wavebed.split.protocol.rejects.Reason`): ``short`` (fewer bytes than a
header), ``magic``, ``version``, ``channel`` (unknown value, or not the one
expected), ``length`` (bytes ≠ header + 8·count), ``session`` (not the
expected session id), ``non_finite`` (NaN/±inf in the payload). A rejected
frame never becomes a :class:`Frame`.

Batches (several frames in one message, docs/ARCHITECTURE.md "The three modes"): the frames
concatenated, each frame's ``count`` delimiting it. :func:`decode_batch` keeps the good
frames and counts the bad ones: a frame whose header is intact but whose
session, channel or payload is bad is skipped alone; a broken header (short,
magic, version, length) loses the frame boundaries, so the rest of the message
is rejected once with that reason.
"""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass, field

import numpy as np

from wavebed.core.run_id import run_hex
from wavebed.split.protocol.rejects import FrameRejected, Reason, RejectCounter

MAGIC = b"WB"
VERSION = 3
HEADER = struct.Struct("<2sBBHHII QQqq")
HEADER_SIZE = HEADER.size  # 48 bytes
UNSTAMPED = -1  # release_tick before the proxy stamps it
_U64 = 1 << 64
_I64 = 1 << 63
_F64 = np.dtype("<f8")


class Channel(enum.IntEnum):
    """Which hop a frame travels; the u8 at offset 3."""

    ROBOT_OUT = 1
    CONTROLLER_IN = 2
    CONTROLLER_OUT = 3
    ROBOT_IN = 4
    CONTROL = 5


class Flag(enum.IntFlag):
    """The u16 flag bits at offset 4.

    END_OF_RUN: the sender's last frame; with DIVERGED its state left the
    bounds (EvaluationConfig.divergence_limit), with STOP it was stopped early
    (interrupted, peer lost, error). HORIZON: a null message for conservative
    synchronisation: it carries no sample and promises no further frame on the
    channel with release tick ≤ its own. On the CONTROL channel, from the
    proxy: HEARTBEAT (real time, at least every 100 ms: the proxy is
    alive) and ABORTED (the session ends now; with STOP the proxy was stopped,
    with PEER_LOST the other side went silent). CLOCK (real time): alone, from
    a side, a request with payload [t1] (its clock); with HEARTBEAT, the
    proxy's answer [t1, t2, t3] (split/session/clock_offset.py, docs/ARCHITECTURE.md
    "Beyond one machine").
    """

    NONE = 0
    END_OF_RUN = 1 << 0
    DIVERGED = 1 << 1
    HORIZON = 1 << 2
    HEARTBEAT = 1 << 3
    STOP = 1 << 4
    ABORTED = 1 << 5
    PEER_LOST = 1 << 6
    CLOCK = 1 << 7


SMALL = 32  # values up to which all_finite tests floats one by one


def all_finite(values: np.ndarray) -> bool:
    """Whether no value is NaN or ±inf. A sample's few values one by one in
    Python floats (~0.25 µs for 6, a numpy reduction costs ~1.2 µs whatever
    the size); larger arrays with numpy."""
    if values.size <= SMALL:
        return all(map(math.isfinite, values.ravel().tolist()))
    return bool(np.isfinite(values).all())


def _readonly_f64(values: object) -> np.ndarray:
    array = np.array(values, dtype=np.float64).reshape(-1)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False, kw_only=True)
class Frame:
    """One sample (or control frame) on one channel; construct with keywords.

    ``payload`` is stored as a read-only 1-D float64 copy. Frames compare equal
    when every header field and every payload value match.
    """

    channel: Channel
    flags: Flag = Flag.NONE
    session: int
    seq: int
    send_tick: int
    release_tick: int = UNSTAMPED
    payload: np.ndarray = field(default_factory=lambda: _readonly_f64(()))

    def __post_init__(self) -> None:
        object.__setattr__(self, "channel", Channel(self.channel))
        object.__setattr__(self, "flags", Flag(self.flags))
        object.__setattr__(self, "payload", _readonly_f64(self.payload))

    def stamped(self, release_tick: int, channel: Channel | None = None) -> Frame:
        """This frame with its release tick set (and, for the proxy, its new channel)."""
        return _trusted_frame(  # a checked frame with two fields changed: no re-check, no copy
            self.channel if channel is None else Channel(channel),
            self.flags,
            self.session,
            self.seq,
            self.send_tick,
            release_tick,
            self.payload,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Frame):
            return NotImplemented
        return self._header() == other._header() and np.array_equal(self.payload, other.payload)

    __hash__ = None  # type: ignore[assignment]

    def _header(self) -> tuple[int, ...]:
        return (self.channel, self.flags, self.session, self.seq, self.send_tick, self.release_tick)


def encode(frame: Frame) -> bytes:
    """The frame's bytes. Raises ValueError for a non-finite payload or an
    out-of-range integer field (the sender's bug, caught before the wire)."""
    _check_ranges(frame)
    if not all_finite(frame.payload):
        raise ValueError("payload is not finite (NaN or inf)")
    return _pack(frame, frame.channel, frame.release_tick)


def encode_stamped(frame: Frame, release_tick: int, channel: Channel) -> bytes:
    """``encode(frame.stamped(release_tick, channel))`` for a frame :func:`decode`
    checked (the proxy's forwarded copy): only the new release tick is checked
    (~1.5 µs less a packet than building and checking the stamped frame)."""
    if not -_I64 <= release_tick < _I64:
        raise ValueError(f"release_tick = {release_tick} is out of range")
    return _pack(frame, channel, release_tick)


def _pack(frame: Frame, channel: int, release_tick: int) -> bytes:
    payload = frame.payload
    header = HEADER.pack(
        MAGIC,
        VERSION,
        channel,
        frame.flags,
        0,
        payload.size,
        0,
        frame.session,
        frame.seq,
        frame.send_tick,
        release_tick,
    )
    return header + payload.astype(_F64, copy=False).tobytes()


def decode(data: bytes, expected_session: int, expected_channel: Channel | None = None) -> Frame:
    """The one frame in ``data``, or FrameRejected (see the module doc for the checks)."""
    frame, end = _decode_at(memoryview(data), 0, expected_session, expected_channel)
    if end != len(data):
        raise FrameRejected(Reason.LENGTH, f"{len(data) - end} bytes after the frame")
    return frame


def decode_batch(
    data: bytes,
    expected_session: int,
    expected_channel: Channel | None = None,
    rejects: RejectCounter | None = None,
) -> list[Frame]:
    """The good frames of a batch, in order; bad ones are counted in ``rejects``."""
    frames: list[Frame] = []
    view = memoryview(data)
    if not view and rejects is not None:
        rejects.add(Reason.SHORT)
    offset = 0
    while offset < len(view):
        try:
            frame, offset = _decode_at(view, offset, expected_session, expected_channel)
            frames.append(frame)
        except _Skipped as skip:
            offset = skip.end
            if rejects is not None:
                rejects.add(skip.reason)
        except FrameRejected as err:
            if rejects is not None:
                rejects.add(err.reason)
            break
    return frames


class _Skipped(FrameRejected):
    """A bad frame with an intact header: the batch continues at ``end``."""

    def __init__(self, reason: Reason, detail: str, end: int):
        super().__init__(reason, detail)
        self.end = end


def _decode_at(
    view: memoryview, offset: int, expected_session: int, expected_channel: Channel | None
) -> tuple[Frame, int]:
    if len(view) - offset < HEADER_SIZE:
        raise FrameRejected(Reason.SHORT, f"{len(view) - offset} < {HEADER_SIZE} bytes")
    magic, version, channel, flags, _, count, _, session, seq, send, release = HEADER.unpack_from(
        view, offset
    )
    if magic != MAGIC:
        raise FrameRejected(Reason.MAGIC, repr(bytes(magic)))
    if version != VERSION:
        raise FrameRejected(Reason.VERSION, f"{version} != {VERSION}")
    if channel not in _CHANNELS:
        raise FrameRejected(Reason.CHANNEL, f"unknown channel {channel}")
    end = offset + HEADER_SIZE + 8 * count
    if end > len(view):
        raise FrameRejected(Reason.LENGTH, f"count {count} needs {end - len(view)} more bytes")
    if session != expected_session:
        raise _Skipped(Reason.SESSION, f"{run_hex(session)} != {run_hex(expected_session)}", end)
    if expected_channel is not None and channel != expected_channel:
        raise _Skipped(Reason.CHANNEL, f"{Channel(channel).name} != {expected_channel.name}", end)
    payload = np.ndarray((count,), _F64, view, offset + HEADER_SIZE).copy()
    if not all_finite(payload):
        raise _Skipped(Reason.NON_FINITE, "NaN or inf in payload", end)
    payload.setflags(write=False)
    frame = _trusted_frame(_CHANNELS[channel], _flag(flags), session, seq, send, release, payload)
    return frame, end


_CHANNELS = {c.value: c for c in Channel}
_FLAGS: dict[int, Flag] = {}


def _flag(bits: int) -> Flag:
    flag = _FLAGS.get(bits)
    if flag is None:
        flag = _FLAGS.setdefault(bits, Flag(bits)) if len(_FLAGS) < 256 else Flag(bits)
    return flag


def _trusted_frame(
    channel: Channel,
    flags: Flag,
    session: int,
    seq: int,
    send: int,
    release: int,
    payload: np.ndarray,
) -> Frame:
    """A Frame from already-checked parts, skipping __post_init__ (decode's hot path)."""
    frame = object.__new__(Frame)
    frame.__dict__.update(  # a frozen dataclass forbids setattr, not its __dict__
        channel=channel,
        flags=flags,
        session=session,
        seq=seq,
        send_tick=send,
        release_tick=release,
        payload=payload,
    )
    return frame


def _check_ranges(frame: Frame) -> None:
    for name, value, low, high in (
        ("session", frame.session, 0, _U64),
        ("seq", frame.seq, 0, _U64),
        ("send_tick", frame.send_tick, -_I64, _I64),
        ("release_tick", frame.release_tick, -_I64, _I64),
        ("flags", int(frame.flags), 0, 1 << 16),
    ):
        if not low <= value < high:
            raise ValueError(f"{name} = {value} is out of range [{low}, {high})")


__all__ = ["HEADER_SIZE", "UNSTAMPED", "VERSION", "Channel", "Flag", "Frame", "FrameRejected"]
__all__ += ["Reason", "RejectCounter", "decode", "decode_batch", "encode", "encode_stamped"]
