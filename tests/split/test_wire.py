"""The wire format (version 3): round trips, and every rejection counted with its reason."""

import math
import struct

import numpy as np
import pytest

from wavebed.core.run_id import run_hex, run_id_from_name
from wavebed.split.protocol import wire
from wavebed.split.protocol.wire import (
    HEADER_SIZE,
    UNSTAMPED,
    Channel,
    Flag,
    Frame,
    FrameRejected,
    Reason,
    RejectCounter,
    decode,
    decode_batch,
    encode,
)

RUN = 0x0123456789ABCDEF  # a session id (random in a real session)
OTHER_RUN = 0xFEDCBA9876543210


def make_frame(
    channel=Channel.ROBOT_OUT,
    width=3,
    seq=7,
    send_tick=42,
    release_tick=UNSTAMPED,
    flags=Flag.NONE,
    session=RUN,
):
    payload = np.linspace(-1.5, 2.5, width)
    return Frame(
        channel=channel,
        flags=flags,
        session=session,
        seq=seq,
        send_tick=send_tick,
        release_tick=release_tick,
        payload=payload,
    )


def rejection(data, expected_channel=None, session=RUN):
    with pytest.raises(FrameRejected) as info:
        decode(data, session, expected_channel)
    return info.value.reason


@pytest.mark.parametrize("channel", list(Channel))
@pytest.mark.parametrize("width", [0, 3, 6])
def test_every_channel_and_width_round_trips(channel, width):
    frame = make_frame(channel=channel, width=width)
    data = encode(frame)
    assert len(data) == HEADER_SIZE + 8 * width
    assert decode(data, RUN, channel) == frame


@pytest.mark.parametrize(
    "flags",
    [
        Flag.NONE,
        Flag.END_OF_RUN,
        Flag.END_OF_RUN | Flag.DIVERGED,
        Flag.END_OF_RUN | Flag.STOP,
        Flag.HORIZON,
        Flag.HEARTBEAT,
        Flag.ABORTED | Flag.STOP,
        Flag.ABORTED | Flag.PEER_LOST,
    ],
)
def test_flags_round_trip(flags):
    decoded = decode(encode(make_frame(flags=flags)), RUN)
    assert decoded.flags == flags
    assert isinstance(decoded.flags, Flag)


@pytest.mark.parametrize("release_tick", [UNSTAMPED, 0, 123_456, -(2**63), 2**63 - 1])
@pytest.mark.parametrize("send_tick", [-5, 0, 2**40])
def test_ticks_round_trip_including_negative(send_tick, release_tick):
    frame = make_frame(send_tick=send_tick, release_tick=release_tick, seq=2**64 - 1)
    assert decode(encode(frame), RUN) == frame


def test_decoded_payload_is_a_read_only_float64_copy():
    data = bytearray(encode(make_frame(width=6)))
    frame = decode(bytes(data), RUN)
    assert frame.payload.dtype == np.float64
    assert not frame.payload.flags.writeable
    np.testing.assert_array_equal(frame.payload, np.linspace(-1.5, 2.5, 6))


def test_frame_copies_its_payload_so_the_caller_cannot_change_it():
    source = np.array([1.0, 2.0, 3.0])
    frame = Frame(channel=Channel.ROBOT_IN, session=RUN, seq=0, send_tick=0, payload=source)
    source[0] = 99.0
    assert frame.payload[0] == 1.0


def test_stamped_sets_release_tick_and_channel():
    frame = make_frame(channel=Channel.ROBOT_OUT)
    stamped = frame.stamped(50, Channel.CONTROLLER_IN)
    assert (stamped.release_tick, stamped.channel) == (50, Channel.CONTROLLER_IN)
    assert frame.release_tick == UNSTAMPED
    assert frame.stamped(9).channel == Channel.ROBOT_OUT


def test_wire_layout_is_little_endian_with_the_documented_offsets():
    data = encode(make_frame(channel=Channel.CONTROLLER_OUT, seq=5, send_tick=-3, width=1))
    assert data[:2] == b"WB"
    assert data[2] == 3 and data[3] == Channel.CONTROLLER_OUT  # wire version 3
    assert struct.unpack_from("<I", data, 8) == (1,)
    assert struct.unpack_from("<QQqq", data, 16) == (RUN, 5, -3, UNSTAMPED)
    assert struct.unpack_from("<d", data, 48) == (-1.5,)


def test_run_id_is_a_stable_u64():
    # blake2b(b"test-run", digest_size=8), little-endian: fixed forever, since
    # Rerun recording ids of saved runs derive from it.
    assert run_id_from_name("test-run") == run_id_from_name("test-run")
    assert 0 <= run_id_from_name("test-run") < 2**64
    assert run_id_from_name("test-run") != run_id_from_name("another-run")
    assert len(run_hex(run_id_from_name("test-run"))) == 16
    # int.from_bytes(hashlib.blake2b(b"", digest_size=8).digest(), "little"), pinned
    assert run_hex(run_id_from_name("")) == "b4b2797457a0a6e4"


def corrupt(data, fmt, offset, value):
    buf = bytearray(data)
    struct.pack_into(fmt, buf, offset, value)
    return bytes(buf)


GOOD = encode(make_frame(width=3))


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"", Reason.SHORT),
        (GOOD[: HEADER_SIZE - 1], Reason.SHORT),
        (b"XY" + GOOD[2:], Reason.MAGIC),
        (corrupt(GOOD, "<B", 2, 1), Reason.VERSION),  # a version 1 frame
        (corrupt(GOOD, "<B", 2, 2), Reason.VERSION),  # version 2: no CLOCK flag yet
        (corrupt(GOOD, "<B", 2, 4), Reason.VERSION),
        (corrupt(GOOD, "<B", 3, 0), Reason.CHANNEL),
        (corrupt(GOOD, "<B", 3, 200), Reason.CHANNEL),
        (GOOD[:-1], Reason.LENGTH),
        (GOOD[:-8], Reason.LENGTH),
        (GOOD + b"\x00", Reason.LENGTH),
        (GOOD + GOOD, Reason.LENGTH),
        (corrupt(GOOD, "<I", 8, 4), Reason.LENGTH),
        (corrupt(GOOD, "<I", 8, 2), Reason.LENGTH),
        (encode(make_frame(session=OTHER_RUN)), Reason.SESSION),
        (corrupt(GOOD, "<d", 48, math.nan), Reason.NON_FINITE),
        (corrupt(GOOD, "<d", 56, math.inf), Reason.NON_FINITE),
        (corrupt(GOOD, "<d", 64, -math.inf), Reason.NON_FINITE),
    ],
    ids=lambda v: v.value if isinstance(v, Reason) else None,
)
def test_bad_frame_is_rejected_with_its_reason(data, reason):
    rejects = RejectCounter()
    rejects.add(rejection(data))
    assert rejects[reason] == 1 and rejects.total == 1


def test_wrong_expected_channel_is_rejected():
    assert rejection(GOOD, expected_channel=Channel.ROBOT_IN) == Reason.CHANNEL


def test_rejection_reasons_are_the_fixed_set():
    # wavebed/split/protocol/rejects.py: decoding, the seal, receiver sanity
    assert {r.value for r in Reason} == {
        *("short", "magic", "version", "channel", "length", "non_finite"),
        *("mac", "replay", "session", "handshake"),
        *("tick", "release", "horizon", "flags"),
    }


def test_reject_counter_is_a_mapping_of_every_reason():
    rejects = RejectCounter()
    rejects.add(Reason.MAC)
    rejects.add("non_finite", 2)
    counts = dict(rejects)
    assert set(counts) == {r.value for r in Reason}
    assert counts["mac"] == 1 and counts["non_finite"] == 2 and rejects.total == 3
    assert counts["short"] == 0


def test_encode_refuses_a_non_finite_payload():
    with pytest.raises(ValueError, match="finite"):
        encode(
            Frame(channel=Channel.ROBOT_OUT, session=RUN, seq=0, send_tick=0, payload=[math.nan])
        )


@pytest.mark.parametrize(
    "field_value", [{"seq": -1}, {"session": 2**64}, {"release_tick": 2**63}, {"flags": 1 << 16}]
)
def test_encode_refuses_out_of_range_header_fields(field_value):
    fields = {"channel": Channel.ROBOT_OUT, "session": RUN, "seq": 0, "send_tick": 0}
    fields.update(field_value)
    with pytest.raises(ValueError, match="out of range"):
        encode(Frame(**fields))


def batch_frames(n=5):
    return [make_frame(seq=i, send_tick=10 + i, width=i % 4) for i in range(n)]


def encode_batch(frames):
    return b"".join(encode(f) for f in frames)


def test_batch_round_trips_in_order():
    frames = batch_frames()
    rejects = RejectCounter()
    assert decode_batch(encode_batch(frames), RUN, Channel.ROBOT_OUT, rejects) == frames
    assert rejects.total == 0


def test_single_frame_is_a_batch_of_one():
    assert decode_batch(GOOD, RUN) == [decode(GOOD, RUN)]


def test_a_batch_is_not_a_single_frame():
    assert rejection(encode_batch(batch_frames(2))) == Reason.LENGTH


def test_empty_batch_decodes_as_short():
    rejects = RejectCounter()
    assert decode_batch(b"", RUN, rejects=rejects) == []
    assert rejects["short"] == 1


def test_batch_keeps_good_frames_around_one_with_a_bad_payload():
    frames = batch_frames(3)
    parts = [encode(f) for f in frames]
    parts[1] = corrupt(parts[1], "<d", 48, math.nan)
    rejects = RejectCounter()
    assert decode_batch(b"".join(parts), RUN, rejects=rejects) == [frames[0], frames[2]]
    assert rejects["non_finite"] == 1 and rejects.total == 1


@pytest.mark.parametrize(
    ("bad", "reason"),
    [
        (encode(make_frame(session=OTHER_RUN, width=2)), Reason.SESSION),
        (encode(make_frame(channel=Channel.CONTROL)), Reason.CHANNEL),
    ],
)
def test_batch_skips_a_frame_of_another_session_or_channel(bad, reason):
    frames = batch_frames(2)
    data = encode(frames[0]) + bad + encode(frames[1])
    rejects = RejectCounter()
    assert decode_batch(data, RUN, Channel.ROBOT_OUT, rejects) == frames
    assert rejects[reason] == 1 and rejects.total == 1


@pytest.mark.parametrize(
    ("tail", "reason"),
    [
        (b"XX" + GOOD[2:] + GOOD, Reason.MAGIC),
        (corrupt(GOOD, "<B", 2, 9) + GOOD, Reason.VERSION),
        (b"WB\x01", Reason.SHORT),
        (GOOD[:-4], Reason.LENGTH),
    ],
    ids=["magic-then-good", "version-then-good", "short-tail", "truncated-tail"],
)
def test_batch_with_a_broken_header_keeps_the_frames_before_it(tail, reason):
    # Past a broken header the frame boundaries are lost: the rest of the
    # message (even a good frame after it) is rejected, and counted once.
    frames = batch_frames(2)
    rejects = RejectCounter()
    assert decode_batch(encode_batch(frames) + tail, RUN, rejects=rejects) == frames
    assert rejects[reason] == 1 and rejects.total == 1


@pytest.mark.parametrize("size", [0, 1, 6, wire.SMALL, wire.SMALL + 1, 400])
def test_all_finite_agrees_with_numpy_for_a_bad_value_anywhere(size):
    values = np.linspace(-1e300, 1e300, size)
    assert wire.all_finite(values) and wire.all_finite(values.reshape(1, -1))
    for bad in (np.nan, np.inf, -np.inf):
        for where in range(size):
            spoiled = values.copy()
            spoiled[where] = bad
            assert not wire.all_finite(spoiled), (bad, where)


def test_encode_stamped_gives_the_bytes_of_the_stamped_frame():
    frame = decode(encode(make_frame(channel=Channel.ROBOT_OUT, seq=7, send_tick=7)), RUN)
    for release in (8, 2**62):
        want = encode(frame.stamped(release, Channel.CONTROLLER_IN))
        assert wire.encode_stamped(frame, release, Channel.CONTROLLER_IN) == want
    with pytest.raises(ValueError, match="release_tick"):
        wire.encode_stamped(frame, 2**63, Channel.CONTROLLER_IN)
