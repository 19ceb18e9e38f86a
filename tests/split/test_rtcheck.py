"""``wavebed rtcheck``: cyclictest parsed right, stalls counted, output well-formed."""

from __future__ import annotations

import json
import os
import shutil
import time

import numpy as np
import pytest

from tests.split.helpers import ROOT, run_cli
from wavebed.split.realtime.clock import TickClock
from wavebed.split.realtime.rtcheck import cyclictest_command, parse_cyclictest, stalls_over

# The frame of `cyclictest -m -p 80 -i 1000 -l 1000 -q -h N` (rt-tests V 2.40, this VM),
# with a histogram made up so that the figures are known.
CYCLICTEST_HEAD = "# /dev/cpu_dma_latency set to 0us\n# Histogram\n"
CYCLICTEST_TAIL = """# Total: {total:09d}
# Min Latencies: 00018
# Avg Latencies: 00031
# Max Latencies: 01500
# Histogram Overflows: {overflows:05d}
# Histogram Overflow at cycle number:
# Thread 0: 00013 00030 00042
"""


def _cyclictest_output(counts: dict[int, int], buckets: int, overflows: int) -> str:
    lines = [f"{i:06d} {counts.get(i, 0):06d}" for i in range(buckets)]
    total = sum(counts.values())
    return (
        CYCLICTEST_HEAD
        + "\n".join(lines)
        + "\n"
        + CYCLICTEST_TAIL.format(total=total, overflows=overflows)
    )


def test_cyclictest_figures_come_from_its_histogram_and_overflows():
    # 900 at 20 µs, 90 at 60 µs, 5 at 550 µs, 5 beyond the histogram: 1000 samples
    text = _cyclictest_output({20: 900, 60: 90, 550: 5}, 600, overflows=5)
    got = parse_cyclictest(text)
    assert got["samples"] == 1000
    assert got["latency_p50_us"] == 20.0
    assert got["latency_p99_us"] == 60.0  # 990 of 1000 at or below 60 µs
    assert got["within_0.5ms_fraction"] == 0.99
    assert got["latency_max_us"] == 1500.0
    assert got["histogram_overflows"] == 5


def test_a_p99_beyond_the_histogram_is_none_not_a_number():
    got = parse_cyclictest(_cyclictest_output({20: 980}, 100, overflows=20))
    assert got["latency_p50_us"] == 20.0 and got["latency_p99_us"] is None


def test_text_that_is_not_cyclictest_output_is_refused():
    with pytest.raises(ValueError):
        parse_cyclictest("Unable to change scheduling policy!\n")


def test_cyclictest_runs_as_many_cycles_as_the_loop_at_the_same_period():
    cmd = cyclictest_command(10.0, 0.002, cpu=1)
    assert cmd[:4] == ["cyclictest", "-m", "-p", "80"]
    assert cmd[cmd.index("-i") + 1] == "2000" and cmd[cmd.index("-l") + 1] == "5000"
    assert cmd[-2:] == ["-a", "1"]


def test_a_stall_is_one_run_of_ticks_later_than_the_threshold():
    # a 12 ms stall makes the next ticks late by 12, 11, ... ms: one stall, not twelve
    late = np.zeros(100)
    late[10:22] = np.arange(12, 0, -1) * 1e-3
    late[50] = 0.030
    late[-1] = 0.006
    assert stalls_over(late, 0.005) == 3
    assert stalls_over(late, 0.020) == 1
    assert stalls_over(late, 0.050) == 0
    assert stalls_over(np.array([0.01, 0.01]), 0.005) == 1  # a stall from tick 0 on


def test_a_clock_that_only_sleeps_is_never_early_and_does_not_spin():
    clock = TickClock(time.time() + 0.01, 0.001, spin=0.0)
    cpu = time.thread_time()
    lateness = [clock.wait(k) for k in range(100)]
    # a 300 µs spin would burn >= 30 ms of CPU in 100 ticks; sleeping costs a few µs a tick
    assert time.thread_time() - cpu < 0.02
    assert min(lateness) >= 0


def test_rtcheck_writes_well_formed_figures_and_says_what_to_expect(tmp_path):
    out = tmp_path / "rtcheck.json"
    done = run_cli(
        "rtcheck", str(ROOT / "scenarios" / "paper_fig9.toml"), "--seconds", "1", "--json", str(out)
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(out.read_text())
    assert result["dt"] == 0.001 and result["margin_s"] == pytest.approx(0.039)
    loop = result["loop"]
    assert loop["ticks"] == 1000
    assert 0 <= loop["lateness_p50_us"] <= loop["lateness_p99_us"] <= loop["lateness_max_us"]
    assert 0 < loop["within_0.5ms_fraction"] <= 1
    assert loop["worst_stall_ms"] == pytest.approx(loop["lateness_max_us"] / 1e3)
    expect = result["expect"]
    assert expect["node_lateness_p99_bound_us"] == pytest.approx(2 * loop["lateness_p99_us"] + 100)
    assert expect["margin_ms"] == pytest.approx(39.0)
    assert expect["stalls_over_margin"] == loop["stalls_over_margin"] >= 0
    ct = result["cyclictest"]
    if shutil.which("cyclictest") and os.geteuid() == 0:
        assert ct["ran"], ct
        assert ct["samples"] == 1000
        assert ct["latency_p99_us"] is None or ct["latency_p99_us"] <= ct["latency_max_us"]
    if os.geteuid() == 0:
        assert result["scheduling"]["policy"] == "SCHED_FIFO"
    text = done.stdout
    assert "own loop (TickClock): p50" in text and "a live run can expect" in text
    assert "with margin 39 ms a packet is late only when a stall exceeds 39 ms" in text


def test_rtcheck_without_cyclictest_and_scheduling(tmp_path):
    out = tmp_path / "rtcheck.json"
    done = run_cli(
        "rtcheck", "--seconds", "0.5", "--no-cyclictest", "--rt", "off", "--json", str(out)
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(out.read_text())
    assert result["cyclictest"]["ran"] is False and "cyclictest: not run" in done.stdout
    assert result["scheduling"]["policy"] == "SCHED_OTHER"
    assert result["margin_s"] == 0.05 and result["loop"]["ticks"] == 500


@pytest.mark.parametrize("bad", [["--dt", "0"], ["--seconds", "0"], ["--seconds", "-1"]])
def test_rtcheck_refuses_a_period_or_duration_that_is_not_positive(bad, capsys):
    from wavebed.cli.parser import build_parser

    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args(["rtcheck", *bad])
    assert stop.value.code == 2 and bad[0] in capsys.readouterr().err
