"""The memory estimate of a run, checked before anything is allocated."""

from __future__ import annotations

import os

import numpy as np
import pytest

from wavebed.core.memory import (
    bytes_per_tick,
    check_run_memory,
    human_bytes,
    memory_limit_bytes,
)
from wavebed.core.schema import ScenarioError
from wavebed.core.signals import SignalLog

# RobotSide.widths() and ControllerSide.widths() of the 3-joint Omni, scattering
ROBOT = {
    "q": 3,
    "qdot": 3,
    "tau_s": 3,
    "tau_motor": 3,
    "z1": 3,
    "v1": 3,
    "fresh": 0,
    "safe_mode": 0,
}
CONTROLLER = {"v2": 3, "uc": 3, "yc": 3, "z2": 3, "xc": 3}


def test_bytes_per_tick_counts_every_column_of_both_sides_twice():
    # 18 + 2 robot values, 15 controller values, 4 of bookkeeping: 39 × 8 B, copied once
    assert bytes_per_tick(ROBOT, CONTROLLER) == 2 * 8 * 39


def test_the_estimate_covers_what_a_signal_log_allocates():
    steps = 1000
    logs = [SignalLog(steps, ROBOT), SignalLog(steps, CONTROLLER)]
    allocated = sum(column.nbytes for log in logs for column in log.columns)
    allocated += 4 * np.zeros(steps, dtype=np.int64).nbytes  # used, lateness, delays
    assert steps * bytes_per_tick(ROBOT, CONTROLLER) == 2 * allocated


def test_the_limit_is_half_of_the_physical_ram():
    ram = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    limit, source = memory_limit_bytes()
    assert limit == ram // 2
    assert source.startswith("half of this machine's") and source.endswith("RAM")


def test_a_normal_run_passes_and_returns_its_estimate():
    # paper_fig6: 40 s at dt = 1 ms, 40 000 ticks × 624 B = 23.8 MiB
    assert check_run_memory(40_000, 0.001, ROBOT, CONTROLLER) == 40_000 * 624


def test_a_run_above_the_limit_is_refused_with_the_numbers():
    # found by an audit: t_end = 1e9 s at dt = 1 ms failed allocating 21.8 TiB for one column
    with pytest.raises(ScenarioError) as info:
        check_run_memory(10**12, 0.001, ROBOT, CONTROLLER)
    text = str(info.value)
    assert text.startswith("t_end: a run of 1,000,000,000,000 ticks (dt = 0.001 s) needs about")
    assert "568 TiB of memory (624 B per tick), above the limit of" in text  # 6.24e14 B
    assert "half of this machine's" in text and "\n" not in text


@pytest.mark.parametrize(
    ("n", "text"),
    [(0, "0 B"), (1023, "1023 B"), (1024, "1 KiB"), (1536, "1.5 KiB"), (24e12, "21.8 TiB")],
)
def test_human_bytes_uses_binary_units(n, text):
    assert human_bytes(n) == text


def test_a_streamed_run_holds_a_bounded_number_of_ticks_whatever_t_end():
    from wavebed.core.memory import STREAMED_TICKS, resident_ticks

    assert resident_ticks(20_000, streamed=True) == 20_000
    assert resident_ticks(10**12, streamed=True) == STREAMED_TICKS
    assert resident_ticks(10**12, streamed=False) == 10**12
    assert check_run_memory(resident_ticks(10**12, True), 0.001, ROBOT, CONTROLLER) > 0


def test_a_streamed_run_above_the_free_disk_space_is_refused(tmp_path):
    from wavebed.core.memory import check_run_disk, disk_bytes_per_tick

    # 35 values of both sides, 4 of bookkeeping, 18 derived: twice on disk at the end
    assert disk_bytes_per_tick(ROBOT, CONTROLLER) == 2 * 8 * (35 + 4 + 18)
    assert check_run_disk(1000, 0.001, tmp_path / "new" / "out", ROBOT, CONTROLLER) == 912_000
    with pytest.raises(ScenarioError, match=r"^t_end: a run of 1,000,000,000,000 ticks"):
        check_run_disk(10**12, 0.001, tmp_path, ROBOT, CONTROLLER)
