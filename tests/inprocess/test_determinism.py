"""The same scenario gives the same bits (virtual time; docs/ARCHITECTURE.md "Determinism")."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wavebed.analysis.results import write_run
from wavebed.core.scenario_load import load_scenario
from wavebed.inprocess import simulate

# wall-clock fields are the only ones allowed to differ between two runs
WALL_CLOCK = {"wall_time_s", "real_time_factor"}


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("paper_fig9", ("t_end=3",)),  # (38): the fastest-varying delays, Ṫ2 up to 0.9948
        ("paper_fig7", ("t_end=2",)),
        ("paper_direct", ()),  # stops at divergence: the stop tick must repeat too
    ],
)
def test_same_scenario_twice_gives_bit_identical_signals(tmp_path, scenarios_dir, name, overrides):
    scenario = load_scenario(scenarios_dir / f"{name}.toml", overrides)
    outs = [tmp_path / "first", tmp_path / "second"]
    for out in outs:
        write_run(out, simulate(scenario), figure=False)  # a fresh run each time

    with np.load(outs[0] / "signals.npz") as a, np.load(outs[1] / "signals.npz") as b:
        assert a.files == b.files and len(a.files) >= 20
        for key in a.files:
            x, y = a[key], b[key]
            assert (x.dtype, x.shape) == (y.dtype, y.shape), key
            assert x.tobytes() == y.tobytes(), key  # bit for bit, NaN patterns included

    first, second = (json.loads((out / "summary.json").read_text()) for out in outs)
    assert {k: v for k, v in first.items() if k not in WALL_CLOCK} == {
        k: v for k, v in second.items() if k not in WALL_CLOCK
    }
