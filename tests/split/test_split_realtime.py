"""Split process in real time: 1 kHz wall-clock ticks, the same result as virtual time."""

from __future__ import annotations

import json

import numpy as np

from tests.split.helpers import ROOT, load_signals, run_cli, sim

SCENARIO = ROOT / "scenarios" / "paper_fig9.toml"


def test_realtime_run_has_no_late_packets_and_matches_virtual_time(tmp_path):
    overrides = ["--set", "t_end=3"]
    done = run_cli(
        "run",
        str(SCENARIO),
        "--mode",
        "realtime",
        "--margin",
        "0.005",
        "--out",
        str(tmp_path / "rt"),
        "--quiet",
        *overrides,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((tmp_path / "rt" / "summary.json").read_text())
    robot, controller = summary["split"]["robot"], summary["split"]["controller"]
    for side in (robot, controller):
        assert side["mode"] == "realtime" and side["ticks"] == 3000
        assert side["packets_late"] == 0  # 5 ms margin on loopback
        assert sum(side["packets_rejected"].values()) == 0
        timing = side["timing"]
        assert timing["ticks"] == 3000
        assert (
            0 <= timing["lateness_p50_us"] <= timing["lateness_p99_us"] <= timing["lateness_max_us"]
        )
        assert 0 <= timing["deadline_misses"] <= 3000
        assert 0 < timing["within_0.5ms_fraction"] <= 1
    # every tick after the first release received exactly one sample per tick
    assert robot["packets_received"] > 2000 and controller["packets_received"] > 2000
    expected = sim(SCENARIO, tmp_path / "virtual", overrides)
    got = load_signals(tmp_path / "rt")
    # no packet was late, so every tick used the same samples as virtual time
    np.testing.assert_allclose(got["q"], expected["q"], rtol=0, atol=1e-9)
    assert got["q"].tobytes() == expected["q"].tobytes()
