"""Split process in real time: 1 kHz wall-clock ticks, the same result as virtual time."""

from __future__ import annotations

import json

import numpy as np

from tests.split.helpers import ROOT, load_signals, run_cli, sim

SCENARIO = ROOT / "scenarios" / "paper_fig9.toml"


def test_realtime_run_matches_virtual_time_wherever_no_packet_was_late(tmp_path):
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
    sides = summary["split"]["robot"], summary["split"]["controller"]
    for side in sides:
        assert side["mode"] == "realtime" and side["ticks"] == 3000
        assert sum(side["packets_rejected"].values()) == 0
        # one sample per tick, less those still in flight at the end ((38): <= 420
        # ticks) and any the last ticks could not drain on a loaded machine
        assert 2000 <= side["packets_received"] < 3000
        # 5 ms playout margin on loopback: measured 0 late in most runs of this
        # 2-core VM when it is quiet, a few % when other jobs steal the cores for
        # > 5 ms; the zero-late target is measured by bench/realtime_timing.py.
        # Here: the counter is sane, and whatever came late is excluded below.
        assert 0 <= side["packets_late"] <= 0.5 * side["packets_received"]
        assert (side["first_late_tick"] is None) == (side["packets_late"] == 0)
        timing = side["timing"]
        assert timing["ticks"] == 3000
        assert (
            0 <= timing["lateness_p50_us"] <= timing["lateness_p99_us"] <= timing["lateness_max_us"]
        )
        assert 0 <= timing["deadline_misses"] <= 3000
        assert 0.5 < timing["within_0.5ms_fraction"] <= 1
    late_ticks = [s["first_late_tick"] for s in sides if s["first_late_tick"] is not None]
    clean = min(late_ticks, default=3000)  # every tick before it used the virtual-time samples
    assert clean > 0
    expected = sim(SCENARIO, tmp_path / "virtual", overrides)
    got = load_signals(tmp_path / "rt")
    np.testing.assert_allclose(got["q"][:clean], expected["q"][:clean], rtol=0, atol=1e-9)
    # and bit for bit: the same samples at the same ticks give the same floats
    assert got["q"][:clean].tobytes() == expected["q"][:clean].tobytes()
