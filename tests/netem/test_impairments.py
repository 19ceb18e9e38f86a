"""Impairments: seeded, keyed by (seed, channel, sequence), with the right rates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netem.delay import ConstantDelay, RandomDelay
from netem.impairments import Impairments, uniform
from netem.link import Link
from netem.release import ReleaseSchedule
from wavebed.core.scenario import BlackoutConfig, GilbertElliottConfig, ImpairmentConfig

DT = 0.001
N = 100_000


def fates(config: ImpairmentConfig, seed: int, channel: str = "T1", n: int = N) -> list[list[int]]:
    model = Impairments(config, seed, channel, DT)
    return [model.fate(s, s) for s in range(n)]


def delivered_fraction(config: ImpairmentConfig, seed: int) -> float:
    return float(np.mean([len(f) > 0 for f in fates(config, seed)]))


KINDS = {
    "bernoulli": ImpairmentConfig(loss=0.3),
    "gilbert_elliott": ImpairmentConfig(
        gilbert_elliott=GilbertElliottConfig(p_enter_bad=0.05, p_leave_bad=0.3, loss_bad=0.9)
    ),
    "duplicate": ImpairmentConfig(duplicate=0.1),
    "jitter": ImpairmentConfig(jitter=0.01),
    "blackout": ImpairmentConfig(blackout=(BlackoutConfig(start=10.0, end=20.0),)),
}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_same_seed_gives_the_same_impairments_and_another_seed_others(kind):
    config = KINDS[kind]
    first, again = fates(config, seed=7, n=30_000), fates(config, seed=7, n=30_000)
    assert first == again
    if kind != "blackout":  # a blackout is a window, not a draw
        assert first != fates(config, seed=8, n=30_000)
        assert first != fates(config, seed=7, channel="T2", n=30_000)


def test_draws_are_keyed_not_sequential():
    # the draw for packet 12345 does not depend on which packets came before
    assert uniform(3, 1, 12345, 0) == uniform(3, 1, 12345, 0)
    assert 0.0 <= uniform(3, 1, 12345, 0) < 1.0
    values = np.array([uniform(1, 1, s, 0) for s in range(N)])
    # a fair uniform: mean 1/2 and variance 1/12 within 5 standard errors
    assert abs(values.mean() - 0.5) < 5 * math.sqrt(1 / 12 / N)
    assert abs(values.var() - 1 / 12) < 5 * math.sqrt(1 / 180 / N)


def test_bernoulli_loss_delivers_one_minus_p_within_five_standard_errors():
    p = 0.3
    tolerance = 5 * math.sqrt(p * (1 - p) / N)  # binomial standard error, 0.0072
    for seed in (0, 1, 2):
        assert abs(delivered_fraction(KINDS["bernoulli"], seed) - (1 - p)) < tolerance


def test_gilbert_elliott_delivers_its_stationary_fraction():
    # stationary P(bad) = p_enter/(p_enter + p_leave) = 0.05/0.35; loss = 0.9 there
    ge = KINDS["gilbert_elliott"].gilbert_elliott
    bad = ge.p_enter_bad / (ge.p_enter_bad + ge.p_leave_bad)
    expected = 1 - bad * ge.loss_bad
    # losses are correlated: the chain's memory 1 - p_enter - p_leave = 0.65
    # inflates the variance by (1 + rho)/(1 - rho) = 4.7; 5 such standard errors
    rho = 1 - ge.p_enter_bad - ge.p_leave_bad
    tolerance = 5 * math.sqrt(expected * (1 - expected) / N * (1 + rho) / (1 - rho))
    for seed in (0, 1):
        assert abs(delivered_fraction(KINDS["gilbert_elliott"], seed) - expected) < tolerance


def test_gilbert_elliott_losses_come_in_bursts():
    runs, current = [], 0
    for fate in fates(KINDS["gilbert_elliott"], seed=0):
        if not fate:
            current += 1
        elif current:
            runs.append(current)
            current = 0
    # independent loss at the same rate would give mean run 1/(1 - 0.129) = 1.15
    assert np.mean(runs) > 2.0


def test_duplication_and_jitter_rates():
    copies = [len(f) for f in fates(KINDS["duplicate"], seed=0)]
    assert abs(np.mean(np.array(copies) == 2) - 0.1) < 5 * math.sqrt(0.09 / N)
    extra = [f[0] for f in fates(KINDS["jitter"], seed=0)]
    assert min(extra) == 0 and max(extra) == 9  # uniform [0, 10 ms) in whole ticks
    assert abs(np.mean(extra) - 4.5) < 0.05


def test_blackout_drops_exactly_the_packets_sent_inside_the_window():
    fate = fates(KINDS["blackout"], seed=0, n=30_000)
    lost = [s for s, f in enumerate(fate) if not f]
    assert lost == list(range(10_000, 20_000))


def test_link_counts_drops_duplicates_and_reordering():
    config = ImpairmentConfig(loss=0.1, duplicate=0.05, jitter=0.005)
    link = Link(ReleaseSchedule(ConstantDelay(0.02), DT), Impairments(config, 0, "T1", DT))
    releases = [link.releases(s) for s in range(20_000)]
    st = link.stats
    assert st.sent == 20_000
    assert st.dropped == sum(1 for r in releases if not r)
    assert st.duplicated == sum(1 for r in releases if len(r) == 2)
    assert st.delivered == sum(len(r) for r in releases)
    assert st.reordered > 1000  # 5 ms jitter at 1 packet/ms reorders most packets
    assert st.min_delay_ticks == 20 and st.max_delay_ticks <= 20 + 4


def test_random_delay_stays_in_its_band_and_under_its_rate_bound():
    delay = RandomDelay(offset=0.1, amplitude=0.05, interval=0.05, rate=0.5, seed=3, channel="T1")
    t = np.arange(0, 20, DT)
    values = delay.over(t)
    assert values.min() >= 0.05 - 1e-12 and values.max() <= 0.15 + 1e-12
    assert np.max(np.abs(np.diff(values)) / DT) <= 0.5 + 1e-9
    assert delay.max_rate <= 0.5
    assert np.array_equal(values, RandomDelay(0.1, 0.05, 0.05, 0.5, 3, "T1").over(t))
    assert not np.array_equal(values, RandomDelay(0.1, 0.05, 0.05, 0.5, 4, "T1").over(t))


ALL_AT_ONCE = ImpairmentConfig(
    loss=0.2,
    duplicate=0.05,
    jitter=0.004,
    gilbert_elliott=GilbertElliottConfig(p_enter_bad=0.01, p_leave_bad=0.2, loss_bad=0.8),
    blackout=(BlackoutConfig(start=3.0, end=3.5),),
)


@pytest.mark.parametrize("kind", [*sorted(KINDS), "all at once"])
@pytest.mark.parametrize("seed", [0, 42])
def test_the_numpy_draws_of_a_window_equal_fate_packet_by_packet(kind, seed):
    config = KINDS.get(kind, ALL_AT_ONCE)
    n = 30_000  # windows of uneven length: the Gilbert-Elliott chain carries across them
    at_once = Impairments(config, seed, "T2", DT)
    windows = at_once.fates(0, 777) + at_once.fates(777, 20_000) + at_once.fates(20_777, 9_223)
    assert windows == fates(config, seed, "T2", n)
