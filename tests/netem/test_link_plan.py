"""The in-process channel plans the link's decisions up front
(docs/decisions/0002-compiled-tick.md).

The schedule is a pure function of (seed, channel, send tick), so
``Link.plan`` decides every send before the run and ``Link.record`` logs and
counts the sends made afterwards. Both must be exactly what the per-tick path
(``Link.releases`` at every send) gives: the same release ticks, the same
packet log, the same counters, and the same Samples out of the channel.
"""

from __future__ import annotations

import numpy as np
import pytest

from netem.link import Link, link_report
from netem.loopback import LoopbackChannel
from tests.conftest import SCENARIOS
from wavebed.core.scenario_load import load_scenario

CASES = [
    ("paper_fig9", "T1"),  # (38): several releases at once on the fast shrink
    ("paper_fig9", "T2"),
    ("paper_fig6", "T1"),  # constant delay
    ("lossy_fig8", "T1"),  # loss, bursts, duplicates, jitter, blackout
    ("lossy_fig8", "T2"),
]


def _link(name: str, channel: str) -> tuple[Link, int]:
    scenario = load_scenario(SCENARIOS / f"{name}.toml", ["t_end=6"])
    return Link.for_channel(scenario, channel), scenario.steps


@pytest.mark.parametrize(("name", "channel"), CASES)
def test_planned_decisions_log_and_counters_equal_the_per_tick_path(name, channel):
    per_tick, steps = _link(name, channel)
    expected = [per_tick.releases(s) for s in range(steps)]
    planned, _ = _link(name, channel)
    plan = planned.plan(steps)
    assert [plan.releases(s) for s in range(steps)] == expected
    sends = steps - 17  # a run that stopped early records only the sends it made
    planned.record(plan, 0, sends)
    replay, _ = _link(name, channel)
    for s in range(sends):
        replay.releases(s)
    assert link_report(planned) == link_report(replay)
    assert planned.stats == replay.stats
    for field, values in replay.log.arrays().items():
        assert planned.log.arrays()[field].tobytes() == values.tobytes(), field


@pytest.mark.parametrize(("name", "channel"), CASES)
def test_a_planned_channel_hands_out_the_samples_of_the_per_tick_channel(name, channel):
    link, steps = _link(name, channel)
    planned = LoopbackChannel(link, 2, 1, sends=steps)
    per_tick = LoopbackChannel(_link(name, channel)[0], 2, 1)
    rng = np.random.default_rng(5)
    for k in range(steps):
        payload = rng.normal(size=2)
        planned.send(k, payload)
        per_tick.send(k, payload)
        a, b = planned.receive(k), per_tick.receive(k)
        assert (a.value.tobytes(), a.fresh, a.unused_energy, a.send_tick) == (
            b.value.tobytes(),
            b.fresh,
            b.unused_energy,
            b.send_tick,
        )
    planned.settle()
    assert planned.link.stats == per_tick.link.stats


@pytest.mark.parametrize(("name", "channel"), CASES)
def test_decisions_planned_in_windows_equal_the_per_tick_path(name, channel):
    """A long run plans its sends a window at a time (bounded memory): the
    windows, in order, decide what the per-tick path decides."""
    per_tick, steps = _link(name, channel)
    expected = [per_tick.releases(s) for s in range(steps)]
    planned, _ = _link(name, channel)
    decided = []
    for start in range(0, steps, 777):
        plan = planned.plan(min(777, steps - start), start)
        decided += [plan.releases(s) for s in range(start, start + len(plan.base))]
        planned.record(plan, start, start + len(plan.base))
    assert decided == expected
    assert planned.stats == per_tick.stats
    for field, values in per_tick.log.arrays().items():
        assert planned.log.arrays()[field].tobytes() == values.tobytes(), field


def test_a_channel_planning_small_windows_hands_out_the_per_tick_samples():
    link, steps = _link("lossy_fig8", "T1")
    windowed = LoopbackChannel(link, 2, 1, sends=steps, window=500)
    per_tick = LoopbackChannel(_link("lossy_fig8", "T1")[0], 2, 1)
    rng = np.random.default_rng(7)
    for k in range(steps):
        payload = rng.normal(size=2)
        windowed.send(k, payload)
        per_tick.send(k, payload)
        a, b = windowed.receive(k), per_tick.receive(k)
        assert (a.send_tick, a.fresh, a.unused_energy) == (b.send_tick, b.fresh, b.unused_energy)
        assert a.value.tobytes() == b.value.tobytes()
        if k % 1000 == 999:
            windowed.settle()  # as a streamed run does at each chunk
    windowed.settle()
    assert windowed.link.stats == per_tick.link.stats
