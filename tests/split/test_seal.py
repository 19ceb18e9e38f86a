"""Sealed messages: the run key's MAC, the trailer, replay counters (split/protocol/seal.py)."""

from __future__ import annotations

import struct

import pytest

from wavebed.split.protocol.rejects import FrameRejected, Reason
from wavebed.split.protocol.seal import (
    TRAILER_SIZE,
    Kind,
    MacKey,
    ReplayGuard,
    Sealer,
    Sender,
    open_message,
)
from wavebed.split.protocol.wire import Channel, Frame, encode

KEY = MacKey(bytes(range(32)))
ROUTE = "wavebed/run/robot/in"
BODY = encode(Frame(channel=Channel.ROBOT_IN, session=9, seq=1, send_tick=1, release_tick=2))


def seal(body=BODY, route=ROUTE, key=KEY, sender=Sender.NETEM, instance=9, kind=Kind.FRAMES):
    return Sealer(key, sender, instance).seal(route, body, kind)


def reason_of(data, key=KEY, route=ROUTE):
    with pytest.raises(FrameRejected) as info:
        open_message(key, data, lambda sender: route)
    return info.value.reason


def test_a_sealed_message_opens_to_its_body_sender_and_counter():
    sealer = Sealer(KEY, Sender.NETEM, 9)
    first, second = (sealer.seal(ROUTE, BODY) for _ in range(2))
    assert len(first) == len(BODY) + TRAILER_SIZE
    opened = open_message(KEY, second, lambda sender: ROUTE)
    assert (opened.sender, opened.kind, opened.instance, opened.counter) == (
        Sender.NETEM,
        Kind.FRAMES,
        9,
        2,
    )
    assert opened.body == BODY


def test_the_trailer_has_the_documented_layout():
    data = seal(kind=Kind.HANDSHAKE)
    magic, version, sender, kind, instance, counter = struct.unpack_from(
        "<2sBBB3xQQ", data, len(BODY)
    )
    assert (magic, version, sender, kind, instance, counter) == (b"WS", 3, 3, 2, 9, 1)


@pytest.mark.parametrize(
    ("offset", "reason"),
    [
        (0, Reason.MAC),  # the body's first byte
        (2, Reason.VERSION),  # the frame's version byte: read first, to name old senders
        (20, Reason.MAC),
        (len(BODY) - 1, Reason.MAC),
        (len(BODY), Reason.MAGIC),  # the trailer's magic
        (len(BODY) + 2, Reason.VERSION),  # the trailer's version
        (len(BODY) + 3, Reason.MAC),  # the sender (now "controller")
        (-20, Reason.MAC),  # the counter
        (-1, Reason.MAC),  # the tag
    ],
)
def test_a_changed_byte_anywhere_is_refused(offset, reason):
    data = bytearray(seal())
    data[offset] ^= 0x01
    assert reason_of(bytes(data)) == reason


def test_another_key_or_another_route_fails_the_mac():
    assert reason_of(seal(key=MacKey(b"another key, 16+ bytes"))) == Reason.MAC
    # a message for the robot's inbox moved to the controller's, or to another run
    assert reason_of(seal(), route="wavebed/run/controller/in") == Reason.MAC
    assert reason_of(seal(), route="wavebed/other-run/robot/in") == Reason.MAC


def test_unsealed_short_and_old_version_messages_are_refused_with_their_reason():
    assert reason_of(BODY) == Reason.MAGIC  # a bare frame: no trailer
    old = bytearray(BODY)
    old[2] = 1
    assert reason_of(bytes(old)) == Reason.VERSION  # what a version 1 node sends
    assert reason_of(b"") == Reason.SHORT
    assert reason_of(seal()[-(TRAILER_SIZE - 1) :]) == Reason.SHORT


def test_the_replay_guard_takes_each_counter_once_and_in_growing_order():
    guard = ReplayGuard()
    assert guard.fresh(1, 1) and guard.fresh(1, 2) and guard.fresh(2, 1)
    assert not guard.fresh(1, 2) and not guard.fresh(1, 1)
    assert guard.fresh(1, 10) and not guard.fresh(1, 9)


def test_a_key_shorter_than_16_bytes_is_refused():
    with pytest.raises(ValueError, match="16 bytes"):
        MacKey(b"short")
    assert MacKey(bytes(100)).tag("r", b"x") != MacKey(bytes(99) + b"\1").tag("r", b"x")
