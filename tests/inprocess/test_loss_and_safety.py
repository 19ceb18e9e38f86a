"""Receivers under loss: the loss policies, the passivity observer, the watchdog."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from robot_side.robots import load_resolved
from robot_side.side import RobotSide
from tests.split.helpers import ROOT
from wavebed.analysis.results import complete_signals, summarize
from wavebed.core.ports import Sample
from wavebed.core.scenario_load import load_scenario
from wavebed.inprocess import simulate

SEEDS = range(20)
BERNOULLI = ["impairments.T1.loss=0.3", "impairments.T2.loss=0.3"]
BURSTS = [
    f"impairments.{ch}.gilbert_elliott={{p_enter_bad=0.01,p_leave_bad=0.02,loss_bad=1.0}}"
    for ch in ("T1", "T2")
]
LOSSES = {"bernoulli": BERNOULLI, "bursts": BURSTS}


@functools.cache
def lossy_run(policy: str, loss: str, seed: int):
    """Thm 1 (paper_fig6 gains) over a 10 ms link losing packets, 3 s."""
    overrides = [
        f"seed={seed}",
        "t_end=3",
        f'robot.loss_policy="{policy}"',
        f'controller.loss_policy="{policy}"',
        "robot.watchdog=10.0",  # the policy alone acts, no safe mode
        "delay.T1.value=0.01",
        "delay.T2.value=0.01",
        *LOSSES[loss],
    ]
    scenario = load_scenario(ROOT / "scenarios" / "paper_fig6.toml", overrides)
    raw = simulate(scenario)
    signals = complete_signals(raw)
    return signals, summarize(raw, signals)


@pytest.mark.slow
@pytest.mark.parametrize("loss", sorted(LOSSES))
@pytest.mark.parametrize("policy", ["zero", "passive_hold"])
def test_passive_policies_never_let_the_channel_generate_energy(policy, loss):
    for seed in SEEDS:
        signals, summary = lossy_run(policy, loss, seed)
        # the balance is exact bookkeeping of (4): rounding only (measured: the
        # minimum is the first tick's +9.25e-4 J, the wave in flight)
        assert signals["channel_energy_balance"].min() >= -1e-12, seed
        assert summary["passivity"]["channel_energy_balance"] >= -1e-12
        assert summary["status"] != "diverged" and summary["max_abs_q"] < 1.2, seed
        assert summary["network"]["T1"]["dropped"] > 0  # the loss really happened


@pytest.mark.slow
@pytest.mark.parametrize("loss", sorted(LOSSES))
def test_hold_generates_energy_in_some_seeded_case(loss):
    # holding re-uses a wave sample that was sent once: the contrast is the point
    minima = [lossy_run("hold", loss, seed)[0]["channel_energy_balance"].min() for seed in SEEDS]
    assert min(minima) < -1e-4  # measured: -1.2e-3 J (Bernoulli), -0.12 J (bursts)


def test_passive_hold_spends_only_energy_that_was_delivered_unused():
    # (37) with no loss: while T shrinks, two samples can be released in one
    # tick (one is superseded unused); while it grows, ticks bring nothing new.
    # passive_hold holds on those ticks with the superseded samples' energy:
    # more incoming wave than zero, less than hold, and still passive.
    totals = {}
    for policy in ("zero", "passive_hold", "hold"):
        scenario = load_scenario(
            ROOT / "scenarios" / "paper_fig7.toml",
            ["t_end=5", f'robot.loss_policy="{policy}"', f'controller.loss_policy="{policy}"'],
        )
        signals = complete_signals(simulate(scenario))
        assert signals["channel_energy_balance"].min() >= -1e-12
        totals[policy] = float(np.sum(np.square(signals["z1"])))
    assert totals["zero"] < totals["passive_hold"] < totals["hold"]


@functools.cache
def blackout_run(name: str):
    overrides = [
        "t_end=40",
        'robot.loss_policy="zero"',
        'controller.loss_policy="zero"',
        "robot.watchdog=0.05",
        "impairments.T1.blackout=[{start=5.0,end=6.0}]",
        "impairments.T2.blackout=[{start=5.0,end=6.0}]",
    ]
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.toml", overrides)
    raw = simulate(scenario)
    signals = complete_signals(raw)
    return scenario, signals, summarize(raw, signals)


def test_blackout_puts_the_robot_in_safe_mode_after_the_watchdog_then_it_settles():
    scenario, signals, summary = blackout_run("paper_fig6")
    safe, fresh = signals["safe_mode"] > 0.5, signals["fresh"] > 0.5
    first_safe = int(np.argmax(safe))
    last_fresh = int(np.nonzero(fresh[:first_safe])[0][-1])
    watchdog_ticks = round(scenario.robot.watchdog / scenario.dt)
    # enters safe mode within the watchdog time plus one tick (here: exactly)
    assert first_safe - last_fresh == watchdog_ticks + 1
    # the last sample before the blackout was sent at 4.999 s, released 0.2 s later
    assert last_fresh == 5199
    assert summary["safety"]["safe_mode_entries"] == 1
    # leaves when samples flow again: (6.0 s + T2 = 6.2 s) - 5.25 s = 0.95 s
    assert summary["safety"]["safe_mode_time_s"] == pytest.approx(0.95, abs=2e-3)
    assert summary["status"] != "diverged" and summary["max_abs_q"] < 1.2
    # and it settles again: at rest, not moving over the last 10 s (measured
    # |q̇| 3e-8 rad/s, drift 1e-7 rad). Thm 1 regulates through wave integrals
    # (12)-(18); the lost second of waves leaves a position offset (measured
    # up to 0.19 rad), the known drift of wave variables under loss.
    assert np.max(np.abs(signals["qdot"][-1])) < 1e-5
    assert np.max(np.abs(signals["q"][-1] - signals["q"][-10_000])) < 1e-4


def test_position_feedback_regulates_to_qd_after_a_blackout():
    # Thm 3 / Cor. 1 feeds q back, so no drift survives the blackout
    _, _, summary = blackout_run("paper_fig8")
    assert summary["safety"]["safe_mode_entries"] == 1
    assert summary["status"] == "converged"
    assert np.max(np.abs(summary["final_error"])) < 1e-6


@pytest.mark.parametrize("name", ["paper_fig6", "paper_direct"])
def test_a_non_finite_command_never_reaches_the_plant(name):
    # paper_direct: the direct robot applied τs = yc(t − T2) as received, so a
    # NaN yc reached the plant (found by the block contract checker)
    model, resolved = load_resolved(load_scenario(ROOT / "scenarios" / f"{name}.toml"))
    robot = RobotSide(resolved, model)
    robot.step(0, Sample(np.full(3, 0.01), True, 0.0, 0))
    out = robot.step(1, Sample(np.array([np.nan, 0.0, np.inf]), True, 0.0, 1))
    assert robot.rejected_commands == 1
    signals = out.signals
    assert signals.safe_mode == 1.0 and np.all(signals.z1 == 0)  # a safe tick: damping only
    np.testing.assert_array_equal(signals.tau_s, 0.04 * signals.qdot)  # τs = b·q̇, b = 0.04
    assert np.isfinite(robot.plant.q).all() and np.isfinite(robot.plant.v).all()
    assert np.isfinite(signals.tau_motor).all() and np.isfinite(out.sent).all()
