"""The receiver's playout buffer: newest released sample wins (docs/ARCHITECTURE.md "Time and
delay")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wavebed.core.playout import PlayoutBuffer


def _sample(send_tick: int) -> np.ndarray:
    return np.array([float(send_tick), -float(send_tick)])


def test_out_of_order_samples_newest_released_wins_and_older_ones_are_dropped():
    buf = PlayoutBuffer(2)
    # (release tick, send tick), pushed in an order unrelated to either
    for release, send in [(10, 5), (8, 3), (12, 2), (9, 7), (15, 9), (15, 8)]:
        buf.push(release, send, _sample(send))
    assert buf.pending == 6
    # tick → send tick in use, stale count after that tick
    timeline = {
        7: (-1, 0),  # nothing released yet
        8: (3, 0),
        9: (7, 0),
        10: (7, 1),  # send 5 released after send 7: older, dropped
        11: (7, 1),
        12: (7, 2),  # send 2: dropped
        14: (7, 2),
        15: (9, 2),  # 8 and 9 together: 9 wins; 8 is superseded, not stale
    }
    for tick, (send, stale) in timeline.items():
        value = buf.take(tick).value
        assert buf.send_tick == send
        assert buf.stale_dropped == stale
        np.testing.assert_array_equal(value, _sample(send) if send >= 0 else np.zeros(2))
    assert buf.pending == 0


def test_nothing_is_used_before_its_release_tick():
    buf = PlayoutBuffer(3)
    buf.push(100, 40, np.ones(3))
    for tick in range(100):
        np.testing.assert_array_equal(buf.take(tick).value, 0.0)
        assert math.isnan(buf.effective_delay(tick, 0.001))
    np.testing.assert_array_equal(buf.take(100).value, 1.0)
    assert buf.effective_delay(100, 0.001) == pytest.approx(0.060)  # (100 − 40) ticks


def test_sample_in_use_is_held_until_a_newer_one_is_released():
    buf = PlayoutBuffer(1)
    buf.push(5, 1, np.array([1.0]))
    buf.push(50, 2, np.array([2.0]))
    held = []
    for tick in (4, 5, 30, 49, 50, 80):
        held.append((float(buf.take(tick).value[0]), buf.effective_delay(tick, 0.001)))
    assert [value for value, _ in held] == [0, 1, 1, 1, 2, 2]
    # the age of the sample in use grows while it is held: (tick − send tick)·dt
    ages = [age for _, age in held[1:]]
    np.testing.assert_allclose(ages, [0.004, 0.029, 0.048, 0.048, 0.078], rtol=1e-12)


def test_a_late_arrival_is_used_at_once_if_it_is_newer():
    # pushed after its release tick has passed (a late packet): used on the next take
    buf = PlayoutBuffer(1)
    buf.push(3, 1, np.array([1.0]))
    buf.take(10)
    buf.push(6, 4, np.array([4.0]))
    assert float(buf.take(11).value[0]) == 4.0
    assert buf.stale_dropped == 0


def test_a_duplicated_sample_is_dropped_and_counted():
    # a duplicated packet: same release and send tick, equal payloads
    buf = PlayoutBuffer(3)
    buf.push(5, 2, np.full(3, 7.0))
    buf.push(5, 2, np.full(3, 7.0))
    np.testing.assert_array_equal(buf.take(5).value, 7.0)
    assert (buf.send_tick, buf.stale_dropped, buf.pending) == (2, 1, 0)


def test_take_hands_out_a_sample_fresh_on_the_tick_a_newer_one_arrives():
    buf = PlayoutBuffer(2, wave_width=2)
    buf.push(5, 1, np.array([3.0, 4.0]))  # ½|x|² = 12.5
    buf.push(5, 2, np.array([1.0, 0.0]))
    before = buf.take(4)
    assert (before.fresh, before.send_tick, before.unused_energy) == (False, -1, 0.0)
    both = buf.take(5)  # send 2 wins; send 1 was delivered, never used
    assert (both.fresh, both.send_tick, both.unused_energy) == (True, 2, 12.5)
    np.testing.assert_array_equal(both.value, [1.0, 0.0])
    held = buf.take(6)
    assert (held.fresh, held.send_tick, held.unused_energy) == (False, 2, 0.0)
    assert held.value is both.value  # held in place, not copied
