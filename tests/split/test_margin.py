"""The default playout margin: clamp(T_min − dt, dt, 50 ms) (wavebed.split.realtime.margin)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from netem.delay import scenario_delay
from netem.release import ReleaseSchedule
from tests.split.helpers import ROOT
from wavebed.cli.node_args import node_options
from wavebed.cli.parser import build_parser
from wavebed.core.scenario_load import load_scenario
from wavebed.split.realtime.margin import MARGIN_CAP_S, default_margin, margin_rule

SCENARIOS = ROOT / "scenarios"


@pytest.mark.parametrize(
    ("smallest", "dt", "margin"),
    [
        (0.040, 0.001, 0.039),  # paper_fig9: T2 = 0.23 − 0.19 sin, min 40 ms
        (0.200, 0.001, 0.050),  # paper_fig6: T2 = 0.2 s, capped at 50 ms
        (0.051, 0.001, 0.050),  # just over the cap
        (0.0015, 0.001, 0.001),  # below two ticks: one tick
        (0.0, 0.001, 0.001),  # no delay at all: one tick
        (0.030, 0.002, 0.028),  # a 2 ms tick: T_min minus that tick
    ],
)
def test_margin_rule_is_smallest_delay_minus_a_tick_within_one_tick_and_50_ms(smallest, dt, margin):
    assert margin_rule(smallest, dt) == pytest.approx(margin, abs=1e-12)
    assert dt <= margin_rule(smallest, dt) <= max(dt, MARGIN_CAP_S)


@pytest.mark.parametrize(
    ("name", "margin"),
    [
        ("paper_fig9", 0.039),  # (38): min T2 = 0.23 − 0.19 = 0.04 s
        ("paper_fig7", 0.049),  # (37): min T1 = min T2 = 0.15 − 0.10 = 0.05 s
        ("paper_fig6", 0.050),  # constant 0.3 / 0.2 s: the cap
    ],
)
def test_default_margin_of_the_paper_scenarios(name, margin):
    assert default_margin(load_scenario(SCENARIOS / f"{name}.toml")) == pytest.approx(margin)


@pytest.mark.parametrize("name", ["paper_fig9", "paper_fig7", "paper_fig6"])
def test_the_proxy_never_has_to_forward_a_sample_before_the_tick_after_it_was_sent(name):
    """Forwarding instant r·dt − margin ≥ (s + 1)·dt for every sample of the run, each
    channel: the rule leaves the proxy at least one tick to receive the sample."""
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    dt, margin = scenario.dt, default_margin(scenario)
    for channel in ("T1", "T2"):
        schedule = ReleaseSchedule(scenario_delay(scenario, channel), dt)
        earliest = min(schedule.release_tick(s) - s for s in range(scenario.steps))
        assert earliest * dt - margin >= dt - 1e-9, (channel, earliest)


def _options(*argv: str):
    args = build_parser().parse_args(["robot", str(SCENARIOS / "paper_fig9.toml"), *argv])
    assert isinstance(args, argparse.Namespace)
    return node_options(args, load_scenario(args.scenario), Path("results"), "r")


def test_the_command_line_uses_the_rule_unless_margin_is_given():
    assert _options().margin == pytest.approx(0.039)
    assert _options("--margin", "0.005").margin == 0.005
