"""A side's checkpoints, written by their own thread (split/results/checkpoints.py)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from wavebed.core.chunks import Journal
from wavebed.split.results.checkpoints import Checkpoints


def test_checkpoints_hold_each_new_stretch_once_in_order_with_its_report(tmp_path):
    q = np.arange(30.0).reshape(10, 3)
    checkpoints = Checkpoints(tmp_path / "robot.chunks", "robot")
    report = tmp_path / "robot.json"
    for first, rows in ((0, 4), (4, 9), (9, 9), (9, 10)):  # (9, 9): nothing new, report only
        assert checkpoints.rows == first
        checkpoints.put(first, {"q": q[first:rows]}, report, json.dumps({"ticks": rows}).encode())
    checkpoints.close()
    journal = Journal(tmp_path / "robot.chunks")
    assert [first for first, _ in journal.paths()] == [0, 4, 9]
    assert journal.column("q").tobytes() == q.tobytes()
    assert json.loads(report.read_text()) == {"ticks": 10}  # the last report written last


def test_a_checkpoint_that_cannot_be_written_is_said_at_the_next_one_and_at_the_end(tmp_path):
    (tmp_path / "robot.chunks").write_text("a file where the folder should be")
    checkpoints = Checkpoints(tmp_path / "robot.chunks", "robot")
    checkpoints.put(0, {"q": np.zeros(3)}, tmp_path / "robot.json", b"{}")
    with pytest.raises(OSError):
        checkpoints.close()
    with pytest.raises(OSError):  # the next checkpoint says it too
        checkpoints.put(3, {"q": np.zeros(3)}, tmp_path / "robot.json", b"{}")


@pytest.mark.slow
def test_a_side_whose_signals_cannot_all_be_saved_ends_in_error_saying_where(tmp_path):
    """The controller's first chunk (5 s) is written; then a file takes its chunk
    folder's place, so the rest cannot be. The run goes on to its end at 7 s; the
    controller says once where its saved signals end, exits non-zero, and its
    final report says error with 5000 of its 7000 ticks saved."""
    from tests.split.nodes import Session

    session = Session(tmp_path, "failed-checkpoint", "--mode", "realtime", "--set", "t_end=7")
    chunks = tmp_path / "controller.chunks"
    try:
        session.all_joined()
        deadline = time.monotonic() + 30
        while not (chunks / "chunk-000000000000.npz").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        chunks.rename(tmp_path / "first-chunk")
        chunks.write_text("in the way")
        codes = session.finish_all()
    finally:
        session.kill_all()
    assert codes["robot"][0] == 0 and codes["controller"][0] != 0, codes
    said = codes["controller"][1]
    assert said.count("its signals could not be saved after tick 5000") == 1, said
    report = json.loads((tmp_path / "controller.json").read_text())
    assert report["final"] is True and report["ended_by"] == "error"
    assert report["ticks"] == 7000 and report["ticks_saved"] == 5000
    first = Journal(tmp_path / "first-chunk")
    assert first.rows() == 5000 and np.isfinite(first.column("uc")).all()
    robot = Journal(tmp_path / "robot.chunks")  # the robot's went as usual
    assert robot.rows() == 7000 and [f for f, _ in robot.paths()] == [0, 5000]


def test_a_report_given_as_a_dict_is_encoded_by_the_writer_beside_its_chunk(tmp_path):
    """The loop hands over the report dict (its JSON costs ~0.25 ms); the chunk's columns
    are a dict too, and must still be written as a chunk, not as JSON."""
    q = np.arange(12.0).reshape(4, 3)
    checkpoints = Checkpoints(tmp_path / "robot.chunks", "robot")
    checkpoints.put(0, {"q": q}, tmp_path / "robot.json", {"ticks": 4, "final": False})
    checkpoints.close()
    assert Journal(tmp_path / "robot.chunks").column("q").tobytes() == q.tobytes()
    assert json.loads((tmp_path / "robot.json").read_text()) == {"ticks": 4, "final": False}
    assert checkpoints.saved == 4


def test_a_report_that_cannot_be_encoded_is_an_error_at_the_end_never_a_silent_success(tmp_path):
    checkpoints = Checkpoints(tmp_path / "robot.chunks", "robot")
    checkpoints.put(0, {"q": np.zeros((2, 3))}, tmp_path / "robot.json", {"q": np.zeros(3)})
    with pytest.raises(OSError, match="not JSON serializable"):
        checkpoints.close()
    assert not (tmp_path / "robot.json").exists()
