"""The paper's claims, run in-process on the Omni model (wavebed.inprocess).

Measured values behind each tolerance are quoted next to it (dt = 1 ms,
substeps = 1, the scenarios' defaults). Bn = 0 unless a scenario says
otherwise: Theorems 1 and 2 are stated for the undamped robot (2).
"""

from __future__ import annotations

import numpy as np
import pytest

from wavebed.analysis import check
from wavebed.core.resolved import resolve
from wavebed.core.scenario_load import load_scenario

# -- Theorem 1: scattering, constant delays -----------------------------------

# (T1 = T2, K2 override, t_end, tolerance on max |q − qd|∞ over the last second)
# Paper gains (Sec. V) except the 1 s case: with K2 = [0.4, 0.6, 0.6] and
# T1 = T2 = 1 s the undamped loop rings for minutes (measured |q − qd|∞ =
# 0.15 rad at 120 s, 0.0073 at 600 s: 16 s of wall time), so that row uses
# K2 = 0.05 N·m/rad, for which the same delay settles in ~20 s.
THEOREM1_CASES = [
    # measured: 2.7e-7 rad over the last second, settles (0.01) at 2.3 s
    pytest.param(0.05, None, 10.0, 1e-4, id="T=0.05s"),
    # measured: 7.4e-5 rad over the last second, settles at 35.7 s
    pytest.param(0.3, None, 80.0, 1e-3, id="T=0.3s"),
    # measured: 9.4e-5 rad over the last second, settles at 18.2 s
    pytest.param(1.0, 0.05, 40.0, 1e-3, id="T=1.0s,K2=0.05"),
]


@pytest.mark.parametrize(("delay", "K2", "t_end", "tol"), THEOREM1_CASES)
def test_theorem1_regulates_for_constant_delays(run_scenario, delay, K2, t_end, tol):
    overrides = [f"delay.T1.value={delay}", f"delay.T2.value={delay}", f"t_end={t_end}"]
    run = run_scenario("paper_fig6", *overrides, *([f"controller.K2={K2}"] if K2 else []))
    assert run.summary["status"] == "converged"  # |q − qd|∞ ≤ 0.01 and |q̇|∞ ≤ 0.01 at t_end
    assert np.max(np.abs(run.last("q", 1.0) - run.qd)) <= tol
    assert np.max(np.abs(run.sig["xc"][-1] - run.qd)) <= tol  # Thm 1, 2): xc → qd


def test_theorem1_paper_fig6_regulates_with_the_papers_delays(run_scenario):
    # Fig. 6: T1 = 0.3 s, T2 = 0.2 s, paper gains, 40 s (the scenario's horizon).
    run = run_scenario("paper_fig6")
    assert run.summary["status"] == "converged"
    # measured 1.03e-3 rad over the last second, 8.5e-4 at t_end: still ringing down
    assert np.max(np.abs(run.last("q", 1.0) - run.qd)) <= 3e-3
    assert all(g.applies for g in check.guarantees(run.raw.resolved))


def test_theorem1_offset_controller_state_shifts_the_limit_by_equation_18(run_scenario):
    # (18): lim q = qd − xc(0) + q(0) = [0.3, 0.6, 0.1] rad for paper_fig6_offset
    run = run_scenario("paper_fig6_offset", "t_end=60")
    s = run.scenario
    limit = run.qd - np.array(s.controller.xc0) + np.array(s.robot.q0)
    np.testing.assert_allclose(limit, [0.3, 0.6, 0.1], atol=1e-15)
    # measured: 2.0e-5 rad over the last second (5.9e-6 at t_end); 3.2e-6 for xc
    assert np.max(np.abs(run.last("q", 1.0) - limit)) <= 1e-4
    assert np.max(np.abs(run.sig["xc"][-1] - run.qd)) <= 1e-4  # xc → qd regardless (Thm 1, 2))
    assert run.summary["status"] == "bounded"  # settled, but not at qd
    np.testing.assert_allclose(run.summary["final_error"], [-0.1, 0.1, -0.2], atol=1e-4)


def test_theorem1_check_flags_the_offset_as_breaking_exact_regulation(scenarios_dir):
    s = load_scenario(scenarios_dir / "paper_fig6_offset.toml")
    by_claim = {g.claim: g for g in check.guarantees(resolve(s, 3))}
    assert by_claim["Thm 1: passive; bounded; xc -> qd"].applies
    assert not by_claim["Thm 1: q -> qd"].applies


# Storage S of Thm 1's proof (analysis.storage_terms): Ṡ = −K1|uc|² ≤ 0 with
# τe ≡ 0 in continuous time. The 1 kHz loop is not exactly passive (zero-order
# hold of τs, forward Euler in xc, semi-implicit Euler plant); the largest
# rise of S is one early bump just after the robot's first wave reaches the
# controller (t ≈ T2 + T1), and it shrinks faster than dt (next test), so it
# is integration error, not a loss of passivity.
STORAGE_CASES = [
    # fig6 delays 0.3/0.2 s: measured rise 3.9e-5·S(0) (at t = 0.53 s)
    pytest.param((), 1e-4, id="T1=0.3,T2=0.2"),
    # 0.05/0.05 s: measured rise 2.35e-3·S(0) (at t = 0.12 s)
    pytest.param(("delay.T1.value=0.05", "delay.T2.value=0.05", "t_end=10"), 5e-3, id="T=0.05"),
]


@pytest.mark.parametrize(("overrides", "rel_tol"), STORAGE_CASES)
def test_theorem1_storage_never_increases_beyond_integration_error(
    run_scenario, overrides, rel_tol
):
    run = run_scenario("paper_fig6", *overrides)
    S = run.sig["S"]
    rise = np.max(S - np.minimum.accumulate(S))
    assert rise == pytest.approx(run.summary["storage_max_rise"], rel=1e-12)
    assert rise <= rel_tol * S[0]
    # S(0) = ½ Σ K2 (xc(0) − qd)² plus the tick-0 wave in flight: 0.134 + 0.000925 J
    assert S[0] == pytest.approx(0.134925, rel=1e-9)
    # and it is dissipated: measured S(t_end)/S(0) = 5.4e-7 (fig6), 4.4e-15 (0.05 s)
    assert S[-1] <= 1e-3 * S[0]


def test_theorem1_storage_rise_shrinks_faster_than_dt(run_scenario):
    # measured rise/S(0) at T = 0.05 s: 7.3e-3 (2 ms), 2.35e-3 (1 ms), 6.9e-4 (0.5 ms)
    fast = ("delay.T1.value=0.05", "delay.T2.value=0.05", "t_end=1")
    coarse = run_scenario("paper_fig6", *fast, "dt=0.001").summary["storage_max_rise"]
    fine = run_scenario("paper_fig6", *fast, "dt=0.0005").summary["storage_max_rise"]
    assert fine < coarse / 2  # measured ratio 3.4


def test_theorem1_is_passive_from_external_torque_to_velocity(run_scenario):
    # Thm 1, 1): S(t) − S(s) ≤ ∫_s^t τeᵀq̇ for all s ≤ t. A push τe on
    # [0.8, 1.2) s supplies W(t) = Σ τeᵀ(q_{k+1} − q_k); S − W must never rise.
    push = [0.02, -0.03, 0.01]  # N·m; small next to the 0.39 N·m peak motor torque
    run = run_scenario(
        "paper_fig6",
        "t_end=4",
        f"robot.external_torque.torque={push}",
        "robot.external_torque.start=0.8",
        "robot.external_torque.duration=0.4",
    )
    q, S = run.sig["q"], run.sig["S"]
    tau_e = np.zeros_like(q)
    tau_e[800:1200] = push
    step = np.zeros_like(q)
    step[:-1] = np.diff(q, axis=0)
    supplied = np.concatenate([[0.0], np.cumsum(np.sum(tau_e * step, axis=1))[:-1]])
    assert np.max(S - np.minimum.accumulate(S)) > 0.05 * S[0]  # the push does add energy
    D = S - supplied
    # measured: the same 3.9e-5·S(0) integration bump as without the push
    assert np.max(D - np.minimum.accumulate(D)) <= 1e-4 * S[0]


# -- Direct transmission (Sec. III) vs scattering ------------------------------


def test_direct_transmission_with_paper_gains_and_delays_diverges_and_stops_early(run_scenario):
    run = run_scenario("paper_direct")
    s = run.summary
    assert (s["status"], s["ended_by"]) == ("diverged", "diverged")
    # measured: |q|∞ passes 2π at 0.59 s of the 20 s asked for
    assert s["t_end"] < 2.0 < s["t_end_requested"] == 20.0
    assert s["max_abs_q"] > run.scenario.evaluation.divergence_limit
    assert run.sig["q"].shape[0] == s["steps"] < run.scenario.steps


def test_same_gains_and_delays_with_scattering_do_not_diverge(run_scenario):
    direct, waves = run_scenario("paper_direct"), run_scenario("paper_fig6")
    assert direct.scenario.controller == waves.scenario.controller
    assert direct.scenario.delay == waves.scenario.delay
    assert waves.summary["status"] != "diverged"
    assert waves.summary["ended_by"] == "finished"
    assert waves.summary["max_abs_q"] < 1.1  # measured 1.02 rad: q2 overshoots at t = 0.87 s


# -- Theorem 2: scattering with gains d1, d2, time-varying delays ---------------


def test_theorem2_stays_bounded_under_delays_37_but_does_not_reach_qd(run_scenario):
    run = run_scenario("paper_fig7")
    s, ev = run.summary, run.scenario.evaluation
    assert all(g["applies"] for g in s["theory"]["guarantees"])  # d² = 0.64 < 0.7906, (20)
    assert s["status"] == "bounded"
    # Fig. 7: stable but off target; measured final error [−0.078, −0.096, −0.051] rad
    assert max(abs(e) for e in s["final_error"]) > ev.converge_tol
    assert max(abs(e) for e in s["final_error"]) > 0.05
    # bounded: measured max |q| = 0.60 rad, max |q̇| = 2.1 rad/s, max |xc − qd| = 0.5 (at t = 0)
    assert s["max_abs_q"] < 1.0
    assert np.max(np.abs(run.sig["qdot"])) < 5.0
    assert np.max(np.abs(run.sig["xc"] - run.qd)) <= np.max(np.abs(run.qd)) + 1e-12


def test_theorem2_storage_stays_below_its_initial_value(run_scenario):
    # (23): Ṡ ≤ −K1|uc|² with τe ≡ 0. Discretely, a sample held for an extra
    # tick while T1 grows puts ½dt|v1|² in flight before it is released: a
    # one-tick bump, measured 3.0e-4·S(0) (at t = 0.345 s); S never exceeds S(0).
    S = run_scenario("paper_fig7").sig["S"]
    assert np.max(S - np.minimum.accumulate(S)) <= 1e-3 * S[0]
    assert np.max(S) <= S[0] * (1 + 1e-12)


# -- Theorem 3 / Corollary 1: position feedback with scattering -----------------


@pytest.mark.parametrize(
    ("name", "T_M", "settles_by"),
    [
        ("paper_fig8", 0.30, 5.0),  # (37): T_M = 0.3 s (Sec. V); measured settling 2.3 s
        ("paper_fig9", 0.47, 8.0),  # (38): T_M = 0.47 s (Sec. V); measured settling 4.9 s
    ],
)
def test_corollary1_regulates_when_K2_is_below_K1_plus_Bn_over_T_M(
    run_scenario, name, T_M, settles_by
):
    run = run_scenario(name)
    s = run.scenario
    bounds = check.delay_bounds(s)
    assert bounds["T_M"] == pytest.approx(T_M, abs=1e-6)  # 1 ms grid reaches the peak to 1e-6 s
    conds = check.conditions(run.raw.resolved)
    assert conds["K1 = b"].holds and conds["K2 bound"].holds
    K2 = np.array(s.controller.K2)
    assert np.all(K2 < (s.controller.K1 + s.robot.damping) / T_M)
    (guarantee,) = check.guarantees(run.raw.resolved)
    assert guarantee.claim.startswith("Cor. 1") and guarantee.applies
    summary = run.summary
    assert summary["status"] == "converged"
    # measured: 1e-14 (fig8) and 5.2e-7 (fig9) rad over the last second
    assert np.max(np.abs(run.last("q", 1.0) - run.qd)) <= 1e-5
    assert summary["settling_time"] is not None and summary["settling_time"] <= settles_by
