"""A run's result directory: strict JSON, complete signals, no temporary files left."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wavebed.analysis.results import human_summary, write_run
from wavebed.core.scenario_load import load_scenario
from wavebed.inprocess import simulate


def _strict(text: str):
    def reject(token):
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=reject)


def test_summary_is_strict_json_with_inf_and_nan_spelled_out(tmp_path, scenarios_dir):
    # torque_limit defaults to inf; the effective delays are NaN before the first sample
    s = load_scenario(scenarios_dir / "paper_fig6.toml", ["t_end=0.5"])
    summary = write_run(tmp_path, simulate(s), figure=False)
    on_disk = _strict((tmp_path / "summary.json").read_text())
    assert on_disk["config"]["robot"]["torque_limit"] == "inf"
    assert on_disk["settling_time"] is None  # 0.5 s is too short to settle
    assert on_disk["status"] == summary["status"] == "bounded"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["signals.npz", "summary.json"]
    with np.load(tmp_path / "signals.npz") as npz:
        assert np.isnan(npz["T1_effective"][:300]).all()
        assert not np.isnan(npz["T1_effective"][300:]).any()


def test_human_summary_states_status_error_and_guarantees(run_scenario):
    summary = run_scenario("paper_direct").summary
    text = human_summary(summary)
    lines = text.splitlines()
    # the direct run is stopped by the divergence check within 1 s of its 20 s (t_end = 20)
    assert summary["ended_by"] == "diverged" and summary["t_end"] < 1
    assert (
        lines[0]
        == f"paper_direct [direct]: diverged at t = {summary['t_end']:.3f} s of 20 s, DIVERGED"
    )
    assert "no       none: direct transmission has no delay-independent guarantee" in text
    assert "settl" not in text  # a settling time only for a converged run


def test_human_summary_of_a_converged_run_states_window_tolerances_and_settling(run_scenario):
    summary = run_scenario("paper_fig9").summary
    assert summary["status"] == "converged"
    line = (
        "  converged: |q - qd| <= 0.01 rad and |qdot| <= 0.01 rad/s over the last 1 s; "
        f"settled at {summary['settling_time']:.3f} s"
    )
    assert line in human_summary(summary).splitlines()
    assert "  applies  Cor. 1: bounded; qdot -> 0 and q -> qd" in human_summary(summary)


def test_a_finished_run_states_its_status_after_how_it_ended(run_scenario):
    summary = run_scenario("paper_fig6").summary
    assert summary["ended_by"] == "finished"
    first = human_summary(summary).splitlines()[0]
    assert first == f"paper_fig6 [scattering]: finished, {summary['status'].upper()}"


@pytest.mark.parametrize("ended_by", ["interrupted", "peer lost", "error"])
def test_a_run_stopped_early_never_prints_a_bare_status(run_scenario, ended_by):
    summary = {**run_scenario("paper_fig6").summary, "ended_by": ended_by, "t_end": 2.5}
    first = human_summary(summary).splitlines()[0]
    assert first.startswith(f"paper_fig6 [scattering]: {ended_by} at t = 2.500 s of ")
    assert first.endswith(f"; status so far: {summary['status']}")
    assert summary["status"].upper() not in human_summary(summary)


def test_a_real_time_run_says_its_late_packets_misses_and_whether_it_equals_virtual_time(
    run_scenario,
):
    base = run_scenario("paper_fig6").summary
    on_time = {"late_packets": 0, "first_late_tick": None, "deadline_misses": 4}
    text = human_summary({**base, "realtime": {**on_time, "equals_virtual_time": True}})
    assert (
        "  real time: equals virtual time: yes (0 late packets); 4 deadline misses"
        in text.splitlines()
    )
    late = {"late_packets": 896, "first_late_tick": 1234, "deadline_misses": 2186}
    text = human_summary({**base, "realtime": {**late, "equals_virtual_time": False}})
    assert (
        "  real time: equals virtual time: no (896 late packets, the first at t = 1.234 s); "
        "2186 deadline misses" in text.splitlines()
    )


def test_human_summary_rounds_max_abs_q_to_four_significant_digits(run_scenario):
    summary = run_scenario("paper_fig6", "t_end=2").summary
    assert len(repr(summary["max_abs_q"])) > 8  # the summary keeps every digit
    (line,) = [x for x in human_summary(summary).splitlines() if "max |q| =" in x]
    assert line.endswith(f"max |q| = {summary['max_abs_q']:.4g} rad")
    none = human_summary({**summary, "max_abs_q": None})
    assert "max |q| = n/a" in none and "n/a rad" not in none


def test_a_run_interrupted_before_its_first_tick_writes_its_summary_and_no_figure(
    tmp_path, scenarios_dir, monkeypatch
):
    # Found by Ctrl-C within the first ~50 ms of `wavebed sim`: the figure of no
    # signals raised KeyError and the command ended with a traceback and exit 1.
    from wavebed import api
    from wavebed.core.playout import PlayoutBuffer

    def interrupted(self, tick):
        raise KeyboardInterrupt

    monkeypatch.setattr(PlayoutBuffer, "take", interrupted)  # the loop's first call
    scenario = load_scenario(scenarios_dir / "paper_fig9.toml")
    raw = api.simulate(scenario, journal=tmp_path / "journal", engine="python")
    result = api.finish(raw, tmp_path, figure=True)
    assert result.summary["ended_by"] == "interrupted" and result.summary["steps"] == 0
    assert json.loads((tmp_path / "summary.json").read_text())["steps"] == 0
    assert not (tmp_path / "figure.png").exists()
    assert "interrupted at t = 0.000 s" in human_summary(result.summary)
