"""A tick too costly to honour a signal within 1 s, or a run of absurd work, is refused
at load in one line naming robot.substeps (wavebed/core/work.py)."""

from __future__ import annotations

import pytest

import wavebed
from wavebed.cli.commands import main
from wavebed.core.work import RUN_JOINT_STEPS, TICK_JOINT_STEPS
from wavebed.native.loop import SEGMENT, next_size


def refused(capsys, tmp_path, *sets: str) -> str:
    args = ["sim", "paper_fig9", "--out", str(tmp_path / "out")]
    for value in sets:
        args += ["--set", value]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    return err[0]


@pytest.mark.parametrize("substeps", [1_000_000, TICK_JOINT_STEPS // 3 + 1])
def test_substeps_whose_tick_would_hold_a_signal_off_are_refused_in_one_line(
    capsys, tmp_path, substeps
):
    line = refused(capsys, tmp_path, f"robot.substeps={substeps}")
    assert line.startswith(f"wavebed: error: robot.substeps: {substeps} substeps x 3 joints")
    assert f"robot.substeps <= {TICK_JOINT_STEPS // 3} for this robot" in line
    assert "honoured within 1 s" in line


def test_a_run_of_absurd_work_is_refused_with_its_estimate(capsys, tmp_path):
    line = refused(capsys, tmp_path, "t_end=500", "robot.substeps=30000")
    assert line.startswith("wavebed: error: t_end, robot.substeps: 500000 ticks x 30000")
    assert "= 4.5e+10 joint-steps, about 28.8 h of physics" in line
    assert f"at most {RUN_JOINT_STEPS:.0e}" in line


def test_the_largest_tick_allowed_passes_the_checks():
    wavebed.prepare(wavebed.load("paper_fig9", {"robot.substeps": TICK_JOINT_STEPS // 3}))


@pytest.mark.parametrize(
    ("rows", "elapsed", "size"),
    [
        (1, 0.07, 1),  # 70 ms a tick: one tick a call
        (1, 0.001, 4),  # at most 4x more than the last call
        (256, 0.0005, SEGMENT),  # fast ticks: the most a call holds
        (1000, 0.5, 100),  # the machine slowed down: 0.05 s of ticks
        (0, 0.0, 1),
    ],
)
def test_a_kernel_call_is_sized_to_return_within_segment_s(rows, elapsed, size):
    assert next_size(rows, elapsed) == size
