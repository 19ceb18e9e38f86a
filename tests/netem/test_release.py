"""The one time-and-delay convention (docs/ARCHITECTURE.md "Time and delay"): release ticks and what
a receiver sees.

The delay is a function of the receive time: at receive tick k the receiver
uses the newest sample sent at or before k − T(k·dt)/dt, and every channel
adds at least one tick. For Ṫ < 1 that is the send tick
    σ(k) = min(floor(k − T(k·dt)/dt + 1e-6), k − 1),
and zeros while σ(k) < 0. (1e-6 is the release rule's tick tolerance:
T/dt is rarely an exact float, 0.3/0.001 = 299.99999999999994.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from netem.delay import PAPER_PRESETS, ConstantDelay, RandomDelay, SinusoidDelay
from netem.link import Link
from netem.loopback import LoopbackChannel
from netem.release import TICK_TOLERANCE, ReleaseSchedule

DT = 0.001
TICKS = 6000  # 6 s: two periods of (37), five of (38)

# Delays with max Ṫ < 1: the convention's formula holds at every tick.
SLOW_DELAYS = {
    "constant 0": ConstantDelay(0.0),
    "constant 0.5 ms": ConstantDelay(0.0005),  # below one tick: still one tick
    "constant 1.5 ms": ConstantDelay(0.0015),
    "constant 0.3 s": ConstantDelay(0.3),
    "sinusoid, max rate 0.63": SinusoidDelay(0.1, 0.05, 2.0, phase=0.3),
    "paper37 T1": PAPER_PRESETS[("paper37", "T1")],  # (37): max Ṫ = 0.2094
    "paper37 T2": PAPER_PRESETS[("paper37", "T2")],
    "paper38 T1": PAPER_PRESETS[("paper38", "T1")],  # (38): max Ṫ = 0.5236
    "paper38 T2": PAPER_PRESETS[("paper38", "T2")],  # (38): max Ṫ = 0.9948
}
# A delay that grows faster than time at times (max Ṫ = 1.885 > 1).
FAST_DELAY = SinusoidDelay(0.2, 0.15, 2.0)


def expected_send_tick(delay, k: int) -> int:
    """σ(k) of the module docstring; −1 means nothing has been released yet."""
    sigma = min(math.floor(k - delay(k * DT) / DT + TICK_TOLERANCE), k - 1)
    return max(sigma, -1)


def _seen_send_ticks(delay, send_first: bool = True) -> list[int]:
    """Drive a channel with payload = send tick + 1 and read back what is in use."""
    channel = LoopbackChannel(Link.delay_only(delay, DT), 1)
    seen = []
    for k in range(TICKS):
        if send_first:  # worst case for causality: the tick-k sample is already pushed
            channel.send(k, np.array([k + 1.0]))
            seen.append(int(channel.receive(k).value[0]) - 1)
        else:
            seen.append(int(channel.receive(k).value[0]) - 1)
            channel.send(k, np.array([k + 1.0]))
    return seen


@pytest.mark.parametrize(
    "send_first", [True, False], ids=["send-then-receive", "receive-then-send"]
)
@pytest.mark.parametrize("name", list(SLOW_DELAYS))
def test_receiver_sees_newest_sample_sent_at_or_before_k_minus_T_of_k(name, send_first):
    delay = SLOW_DELAYS[name]
    seen = _seen_send_ticks(delay, send_first)
    expected = [expected_send_tick(delay, k) for k in range(TICKS)]
    assert seen == expected  # exact: ticks are integers


@pytest.mark.parametrize("name", list(SLOW_DELAYS))
def test_receiver_gets_zeros_before_the_first_release(name):
    delay = SLOW_DELAYS[name]
    channel = LoopbackChannel(Link.delay_only(delay, DT), 2)
    first = ReleaseSchedule(delay, DT).release_tick(0)
    for k in range(first + 1):
        channel.send(k, np.full(2, k + 1.0))
        got = channel.receive(k).value
        if k < first:
            np.testing.assert_array_equal(got, 0.0)
            assert channel.buffer.send_tick == -1
        else:  # the first release (with a shrinking delay, several samples at once)
            assert channel.buffer.send_tick == expected_send_tick(delay, k) >= 0
            np.testing.assert_array_equal(got, channel.buffer.send_tick + 1.0)
    # the first release is the first tick whose k − T(k)/dt reaches 0 (and k ≥ 1)
    assert first == max(1, min(k for k in range(TICKS) if k - delay(k * DT) / DT >= -1e-6))


@pytest.mark.parametrize("name", [*SLOW_DELAYS, "fast"])
def test_release_ticks_are_non_decreasing_and_at_least_one_tick_late(name):
    delay = SLOW_DELAYS.get(name, FAST_DELAY)
    schedule = ReleaseSchedule(delay, DT)
    releases = np.array([schedule.release_tick(s) for s in range(TICKS)])
    assert np.all(np.diff(releases) >= 0)
    assert np.all(releases >= np.arange(TICKS) + 1)
    # the release rule itself: r − T(r)/dt ≥ s, and r is the first such tick ≥ s + 1
    for s in range(0, TICKS, 97):
        r = releases[s]
        assert r - delay(r * DT) / DT >= s - TICK_TOLERANCE
        earlier = range(s + 1, r)
        assert all(j - delay(j * DT) / DT < s - TICK_TOLERANCE for j in earlier)


@pytest.mark.parametrize(
    "delay",
    [
        ConstantDelay(0.3),
        SinusoidDelay(0.2, 0.05, 0.5, phase=-math.pi / 2),  # rising for t in [0, 1) s
    ],
    ids=["constant", "rising sinusoid"],
)
def test_release_ticks_strictly_increase_when_the_delay_does_not_shrink(delay):
    # 0 ≤ Ṫ < 1: r − T(r)/dt grows by at most one per tick, so no two samples
    # share a release tick and none is skipped.
    schedule = ReleaseSchedule(delay, DT)
    releases = np.array([schedule.release_tick(s) for s in range(1000)])
    releases = releases[releases < 1000]  # received while the delay still rises
    assert len(releases) > 500
    assert np.all(np.diff(releases) >= 1)


@pytest.mark.parametrize(
    "key", [("paper37", "T1"), ("paper37", "T2"), ("paper38", "T1"), ("paper38", "T2")]
)
def test_paper_presets_release_several_samples_at_once_while_the_delay_shrinks(key):
    # Ṫ < 0 makes r − T(r)/dt grow faster than one per tick, so some release
    # ticks carry two samples (the newest wins; nothing moves backwards).
    # Release ticks are therefore NOT strictly increasing for (37)/(38),
    # only non-decreasing; the in-use send tick is non-decreasing.
    delay = PAPER_PRESETS[key]
    schedule = ReleaseSchedule(delay, DT)
    releases = np.array([schedule.release_tick(s) for s in range(TICKS)])
    assert np.any(np.diff(releases) == 0)
    seen = np.array(_seen_send_ticks(delay))
    assert np.all(np.diff(seen) >= 0)


def test_fast_varying_delay_never_moves_the_signal_backwards():
    # With Ṫ > 1 the formula σ(k) would go backwards in time; newest-wins holds
    # the newest released sample instead: the in-use tick is the running max.
    seen = np.array(_seen_send_ticks(FAST_DELAY))
    formula = np.array([expected_send_tick(FAST_DELAY, k) for k in range(TICKS)])
    assert np.any(np.diff(formula) < 0)  # the delay really outruns time here
    np.testing.assert_array_equal(seen, np.maximum.accumulate(formula))


@pytest.mark.parametrize(
    ("seconds", "ticks"),
    [(0.3, 300), (0.2, 200), (0.05, 50), (1.0, 1000), (0.001, 1), (0.0, 1), (0.0004, 1)],
)
def test_constant_delay_is_exactly_its_tick_count_at_1_ms(seconds, ticks):
    # 0.3 / 0.001 = 299.99999999999994 in float64: still exactly 300 ticks.
    schedule = ReleaseSchedule(ConstantDelay(seconds), DT)
    assert [schedule.release_tick(s) - s for s in range(2000)] == [ticks] * 2000
    assert schedule.max_ticks == ticks


def test_release_schedule_answers_out_of_order_queries_like_in_order_ones():
    # the split-process proxy may stamp samples out of order
    delay = PAPER_PRESETS[("paper38", "T2")]
    in_order = ReleaseSchedule(delay, DT)
    reference = [in_order.release_tick(s) for s in range(3000)]
    shuffled = ReleaseSchedule(delay, DT)
    order = np.random.default_rng(3).permutation(3000)
    got = {int(s): shuffled.release_tick(int(s)) for s in order}
    assert [got[s] for s in range(3000)] == reference


@pytest.mark.parametrize("name", [*SLOW_DELAYS, "fast", "random"])
def test_release_ticks_computed_at_once_equal_the_per_send_path_bit_for_bit(name):
    # the in-process run plans every send's release tick up front with numpy
    # (ReleaseSchedule.release_ticks); it must decide exactly as release_tick
    # does send by send: the non-monotone "fast" delay takes the scalar loop
    delay = {"fast": FAST_DELAY, "random": RandomDelay(0.1, 0.05, 0.01, 0.5, 3, "T1")}.get(
        name, SLOW_DELAYS.get(name)
    )
    per_send = ReleaseSchedule(delay, DT)
    expected = np.array([per_send.release_tick(s) for s in range(TICKS)], dtype=np.int64)
    at_once = ReleaseSchedule(delay, DT).release_ticks(TICKS)
    assert at_once.dtype == np.int64
    assert at_once.tobytes() == expected.tobytes()
