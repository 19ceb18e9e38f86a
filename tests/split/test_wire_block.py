"""Blocks of samples (split/protocol/wire_block.py): the same bytes as the frames they hold."""

import numpy as np
import pytest

from wavebed.split.protocol import wire, wire_block
from wavebed.split.protocol.wire import UNSTAMPED, Channel, Frame

RUN = 0x0123456789ABCDEF


@pytest.mark.parametrize("width", [3, 6])
def test_one_sample_encodes_to_the_bytes_of_its_frame_and_of_a_longer_block(width):
    rng = np.random.default_rng(width)
    rows = rng.normal(size=(2, width)) * 10.0 ** rng.integers(-300, 300, size=(2, width))
    one = wire_block.encode_block(Channel.ROBOT_OUT, RUN, 41, rows[:1], 10_000)
    two = wire_block.encode_block(Channel.ROBOT_OUT, RUN, 41, rows, 10_000)
    frame = Frame(channel=Channel.ROBOT_OUT, session=RUN, seq=41, send_tick=41, payload=rows[0])
    assert one == [wire.encode(frame)]
    assert one[0] == two[0][: len(one[0])]  # the block's first record (the numpy path)
    (decoded,) = wire.decode_batch(one[0], RUN)
    assert decoded.release_tick == UNSTAMPED and np.array_equal(decoded.payload, rows[0])


def test_a_sample_that_is_not_finite_is_refused_before_the_wire():
    with pytest.raises(ValueError, match="not finite"):
        wire_block.encode_block(Channel.ROBOT_OUT, RUN, 0, np.array([[0.0, np.nan, 1.0]]), 1000)
