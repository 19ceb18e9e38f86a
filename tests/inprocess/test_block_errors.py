"""A user's block that fails mid-run ends the run with its ticks so far and one line.

The blocks (tests/inprocess/failing_blocks.py) pass the contract checker at
load and fail at tick 501: they raise, or send a vector one float wider than
their ports declare. ``wavebed sim`` writes the 501 ticks before (summary
``ended_by: error`` with the block's ``error``), says in one line which block
failed, when and with which error, and where the traceback is; exit 1.
``wavebed.run`` raises BlockError once it wrote the same result.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import wavebed
from tests.inprocess.failing_blocks import MESSAGE, TICK
from wavebed.cli.commands import main

BLOCKS = "tests.inprocess.failing_blocks"
RAISES = f'controller.block="{BLOCKS}:RaisesMidRun"'
WIDENS = f'controller.block="{BLOCKS}:WidensMidRun"'
REFERENCE = ('reference.kind="block"', f'reference.block="{BLOCKS}:RaisesMidRunReference"')


def sim(tmp_path, capsys, *sets: str, scenario: str = "paper_fig6", extra=()):
    args = ["sim", scenario, "--set", "t_end=2", "--out", str(tmp_path / "out"), "--no-figure"]
    for value in sets:
        args += ["--set", value]
    code = main([*args, *extra])
    return code, capsys.readouterr()


def written(tmp_path) -> tuple[dict, int]:
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    with np.load(tmp_path / "out" / "signals.npz") as data:
        return summary, len(data["t"])


@pytest.mark.parametrize(
    ("sets", "key", "error"),
    [
        ((RAISES,), f"controller.block {BLOCKS}:RaisesMidRun", f"RuntimeError: {MESSAGE}"),
        ((WIDENS,), f"controller.block {BLOCKS}:WidensMidRun", "sent vector has shape (4,)"),
        (REFERENCE, f"reference.block {BLOCKS}:RaisesMidRunReference", MESSAGE),  # compiled
    ],
    ids=["raises", "widens", "reference-compiled"],
)
def test_a_block_failing_mid_run_ends_sim_with_its_ticks_and_one_line(
    tmp_path, capsys, sets, key, error
):
    code, told = sim(tmp_path, capsys, *sets)
    assert code == 1
    lines = told.err.strip().splitlines()
    assert len(lines) == 1, told.err
    assert lines[0].startswith(f"wavebed sim: error: {key} failed at tick {TICK} (t = 0.501 s)")
    assert error in lines[0] and "--log-level debug" in lines[0]
    summary, rows = written(tmp_path)
    assert summary["ended_by"] == "error" and summary["steps"] == rows == TICK
    assert summary["error"]["block"] == key and summary["error"]["tick"] == TICK
    assert error in summary["error"]["message"]
    assert "error at t = 0.501 s of 2 s" in told.out


def test_a_block_failing_mid_run_keeps_the_python_loops_ticks_before(tmp_path, capsys):
    # the ticks before the failure are the ticks the same block gives when it does not fail
    sim(tmp_path, capsys, RAISES)
    sim(tmp_path / "ok", capsys, 'controller.block="examples.pd_wave:PDWaveController"')
    with (
        np.load(tmp_path / "out" / "signals.npz") as a,
        np.load(tmp_path / "ok" / "out" / "signals.npz") as b,
    ):
        for name in ("q", "xc", "z2", "T1_effective"):
            assert a[name].tobytes() == b[name][:TICK].tobytes()


def test_the_traceback_of_a_failed_block_is_printed_at_log_level_debug(tmp_path, capsys):
    code, told = sim(tmp_path, capsys, RAISES, extra=("--log-level", "debug"))
    assert code == 1
    assert "Traceback (most recent call last)" in told.err
    assert "failing_blocks.py" in told.err and "During handling" not in told.err


def test_the_api_raises_block_error_after_writing_the_ticks_so_far(tmp_path):
    scenario = wavebed.load(
        "paper_fig6", {"t_end": 2, "controller.block": f"{BLOCKS}:RaisesMidRun"}
    )
    with pytest.raises(wavebed.BlockError, match=f"failed at tick {TICK}") as caught:
        wavebed.run(scenario, out=tmp_path / "out", figure=False)
    result = caught.value.result
    assert result.exit_code == 1 and result.summary["ended_by"] == "error"
    assert isinstance(caught.value.__cause__, RuntimeError)
    assert str(caught.value.__cause__) == MESSAGE
    assert written(tmp_path) == (result.summary, TICK)


def test_the_api_in_memory_raises_block_error_with_the_ticks_so_far():
    scenario = wavebed.load(
        "paper_fig6", {"t_end": 2, "controller.block": f"{BLOCKS}:WidensMidRun"}
    )
    with pytest.raises(wavebed.BlockError) as caught:
        wavebed.run(scenario)
    assert len(caught.value.result.signals["q"]) == TICK
