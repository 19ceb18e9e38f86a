"""Streamed signal logs: chunks of a bounded size, every row once, readable
after ``kill -9`` (docs/ARCHITECTURE.md "Streamed signals")."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from wavebed.core.chunks import JOURNAL, ChunkJoin, Journal
from wavebed.core.signals import CHUNK_ROWS, SignalLog

ROOT = Path(__file__).resolve().parents[2]
WIDTHS = {"q": 3, "fresh": 0}


def _rows(k: int) -> tuple[np.ndarray, float]:
    return np.array([k, k + 0.5, -k], dtype=float), float(k % 2)


def _write(log: SignalLog, rows: int) -> None:
    for k in range(rows):
        log.write(k, *_rows(k))


@pytest.mark.parametrize("chunk_rows", [1, 63, 64, 100, 777, 1000, 5000])
def test_a_streamed_log_hands_over_every_row_once_in_order(chunk_rows):
    # 1000 rows: a multiple of some chunk sizes, not of others, larger than one of them
    whole = SignalLog(1000, WIDTHS)
    _write(whole, 1000)
    got: list[tuple[int, dict]] = []

    def keep(first: int, columns: dict) -> None:
        got.append((first, {n: v.copy() for n, v in columns.items()}))  # the log reuses them

    streamed = SignalLog(1000, WIDTHS, keep, chunk_rows)
    _write(streamed, 1000)
    streamed.close()
    assert [f for f, _ in got] == list(range(0, 1000, chunk_rows))
    assert all(len(c["q"]) == chunk_rows for _, c in got[:-1])
    for name, values in whole.arrays().items():
        assert np.array_equal(np.concatenate([c[name] for _, c in got]), values)


def test_the_resident_rows_do_not_grow_with_the_run():
    # the mechanism behind the flat memory: a log of 10**12 ticks allocates one chunk
    log = SignalLog(10**12, WIDTHS, lambda f, c: None, 100)
    assert all(len(column) == 100 for column in log.columns)
    _write(log, 1050)
    assert log.chunks_handed == 10 and len(log.arrays()["q"]) == 50
    assert all(len(column) == 100 for column in log.columns)


def test_a_log_without_a_sink_keeps_every_row():
    log = SignalLog(1000, WIDTHS)
    _write(log, 1000)
    assert len(log.arrays()["q"]) == 1000 and log.chunks_handed == 0


def test_a_log_in_segments_gives_any_resident_rows_and_forgets_what_was_saved():
    # the split sides' log (docs/ARCHITECTURE.md "Streamed signals"): rows by run number, across
    # segment bounds
    whole = SignalLog(1000, WIDTHS)
    _write(whole, 1000)
    log = SignalLog(10**12, WIDTHS, segment_rows=100)  # steps does not size it
    _write(log, 1000)
    expect = whole.arrays()
    for first, stop in ((0, 100), (0, 1000), (50, 250), (99, 101), (300, 300), (999, 1000)):
        got = log.between(first, stop)
        assert all(np.array_equal(got[n], v[first:stop]) for n, v in expect.items())
    view = log.between(0, 100)["q"]
    log.forget_before(250)  # rows 0-199 are saved: their two segments go
    assert log.first_resident == 200 and len(log.segments) == 8
    assert np.array_equal(view, expect["q"][:100])  # a view handed out stays valid
    assert np.array_equal(log.arrays()["q"], expect["q"][200:])
    with pytest.raises(IndexError, match="not all resident"):
        log.between(150, 300)
    log.forget_before(10**6)  # never past what was flushed, the last segment stays
    assert log.first_resident == 900 and len(log.between(900, 1000)["q"]) == 100


def test_a_join_keeps_the_rows_every_log_has_and_adds_its_extras(tmp_path):
    journal = Journal(tmp_path / JOURNAL)
    join = ChunkJoin(2, journal.write, lambda first, c: {**c, "k": first + np.arange(len(c["q"]))})
    a = SignalLog(10**9, WIDTHS, join.sink(0), 64)
    b = SignalLog(10**9, {"x": 0}, join.sink(1), 64)
    for k in range(200):
        a.write(k, *_rows(k))
        b.write(k, float(k))
    a.write(200, *_rows(200))  # a stop between the two logs of tick 200
    a.close(), b.close()
    join.finish()
    assert journal.rows() == join.rows == 200
    assert np.array_equal(journal.column("k"), np.arange(200))
    assert np.array_equal(journal.column("x"), np.arange(200.0))
    assert [first for first, _ in journal.chunks()] == [0, 64, 128, 192]


def test_the_journal_reads_complete_chunks_only_up_to_a_gap(tmp_path):
    journal = Journal(tmp_path)
    for first in (0, 10, 30):  # rows 20-29 missing
        journal.write(first, {"x": np.arange(first, first + 10.0)})
    (tmp_path / ".chunk-000000000040.npz.123.ab.tmp").write_bytes(b"half a file")
    assert [f for f, _ in journal.chunks()] == [0, 10] and journal.rows() == 20


@pytest.mark.slow
def test_after_kill_9_the_journal_holds_every_complete_chunk(tmp_path):
    out = tmp_path / "out"
    args = [sys.executable, "-m", "wavebed", "sim", str(ROOT / "scenarios" / "paper_fig9.toml")]
    args += ["--set", "t_end=600", "--out", str(out), "--quiet", "--no-figure", "--rerun", "off"]
    child = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    journal = Journal(out / JOURNAL)
    deadline = time.monotonic() + 120
    while journal.rows() < 2 * CHUNK_ROWS and time.monotonic() < deadline:
        assert child.poll() is None, child.stderr.read() if child.stderr else ""
        time.sleep(0.2)
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    rows = journal.rows()
    assert rows >= 2 * CHUNK_ROWS and rows % CHUNK_ROWS == 0
    assert not (out / "signals.npz").exists()
    # what was streamed is what a run held whole gives for those ticks, bit for bit
    from wavebed.core.scenario_load import load_scenario
    from wavebed.inprocess import simulate

    scenario = load_scenario(ROOT / "scenarios" / "paper_fig9.toml", [f"t_end={rows * 0.001}"])
    whole = simulate(scenario)
    assert whole.steps == rows
    for name in ("q", "qdot", "tau_s", "T1_effective", "T2_release_tick"):
        assert journal.column(name).tobytes() == whole.signals[name].tobytes(), name
