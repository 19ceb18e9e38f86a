"""A run's result directory: strict JSON, complete signals, no temporary files left."""

from __future__ import annotations

import json

import numpy as np

from wavebed.analysis.results import human_summary, write_run
from wavebed.core.scenario import load_scenario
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
    text = human_summary(run_scenario("paper_direct").summary)
    lines = text.splitlines()
    assert lines[0] == "paper_direct [direct]: DIVERGED"
    assert "no       none: direct transmission has no delay-independent guarantee" in text
    assert "settling (|q - qd| <= tol): never" in text
