"""The analysis of a streamed run, chunk after chunk, gives the bits of the
analysis of the run held whole (docs/ARCHITECTURE.md "Streamed signals")."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

import wavebed.core.signals as signals
from wavebed.analysis.results import complete_signals, summarize, write_run
from wavebed.analysis.stream import Thinned, write_npz
from wavebed.core.chunks import JOURNAL, Journal
from wavebed.core.scenario_load import load_scenario
from wavebed.inprocess import simulate

VOLATILE = ("wall_time_s", "real_time_factor")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lossy_fig8", "paper_fig9", "paper_direct"])
def test_a_streamed_run_gives_the_signals_and_summary_of_the_run_held_whole(
    name, scenarios_dir, tmp_path, monkeypatch
):
    # lossy_fig8: losses, duplicates, jitter and a blackout; 777 rows a chunk: the
    # samples in flight and the running sums cross chunk boundaries at odd places
    scenario = load_scenario(scenarios_dir / f"{name}.toml", ["t_end=5.0"])  # blackout 4-4.5 s
    whole = simulate(scenario)
    expected, summary = complete_signals(whole), summarize(whole, complete_signals(whole))
    monkeypatch.setattr(signals, "CHUNK_ROWS", 777)
    streamed = simulate(scenario, journal=tmp_path / JOURNAL)
    assert streamed.signals == {} and streamed.journal is not None
    got = write_run(tmp_path, streamed, figure=False)
    with np.load(tmp_path / "signals.npz") as data:
        assert sorted(data.files) == sorted(expected)
        for key, values in expected.items():
            assert data[key].tobytes() == values.tobytes() and data[key].shape == values.shape, key
    same = {k: v for k, v in got.items() if k not in VOLATILE}
    assert same == {k: v for k, v in summary.items() if k not in VOLATILE}
    assert not (tmp_path / JOURNAL).exists()  # removed once every file is written


def test_signals_npz_streamed_from_chunks_is_what_np_savez_writes(tmp_path):
    journal = Journal(tmp_path / JOURNAL)
    rng = np.random.default_rng(1)
    whole = {"q": rng.normal(size=(1000, 3)), "fresh": rng.normal(size=1000)}
    whole["tick"] = np.arange(1000, dtype=np.int64)
    for first in range(0, 1000, 300):
        journal.write(first, {k: v[first : first + 300] for k, v in whole.items()})
    write_npz(tmp_path / "signals.npz", journal)
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, **whole)
    assert (tmp_path / "signals.npz").read_bytes() != b""  # zip64 entries: bytes differ, arrays not
    with np.load(tmp_path / "signals.npz") as got, np.load(io.BytesIO(buffer.getvalue())) as want:
        assert got.files == want.files
        for key in want.files:
            assert got[key].dtype == want[key].dtype and np.array_equal(got[key], want[key])


@pytest.mark.parametrize("steps", [10, 20_000, 20_001, 3_600_000])
def test_the_figure_keeps_at_most_its_limit_of_rows_on_the_tick_grid(steps):
    thinned = Thinned(steps)
    for first in range(0, min(steps, 200_000), 8192):
        t = np.arange(first, min(first + 8192, steps), dtype=float)
        thinned.step(first, {"t": t})
    kept = thinned.arrays()["t"]
    assert len(kept) <= 20_000 and kept[0] == 0
    assert np.all(np.diff(kept) == thinned.stride)
    assert thinned.stride == (1 if steps <= 20_000 else -(-steps // 20_000))


def test_an_open_ended_run_halves_its_figure_rows_as_it_grows():
    thinned = Thinned(0, limit=1000)  # steps unknown
    for first in range(0, 100_000, 777):
        thinned.step(first, {"t": np.arange(first, min(first + 777, 100_000), dtype=float)})
    kept = thinned.arrays()["t"]
    assert 500 <= len(kept) <= 1000 and np.all(np.diff(kept) == thinned.stride)


@pytest.mark.slow
def test_a_long_run_says_its_figure_is_decimated(scenarios_dir, tmp_path, monkeypatch):
    monkeypatch.setattr("wavebed.analysis.stream.FIGURE_ROWS", 1000)
    scenario = load_scenario(scenarios_dir / "paper_fig9.toml", ["t_end=3.0"])
    summary = write_run(tmp_path, simulate(scenario, journal=tmp_path / JOURNAL))
    assert summary["figure_every_nth_tick"] == 3
    assert json.loads((tmp_path / "summary.json").read_text())["figure_every_nth_tick"] == 3
    assert (tmp_path / "figure.png").stat().st_size > 0
