"""`wavebed bench --quick` runs every benchmark in seconds and writes well-formed results.

Timing figures depend on the machine and its load, so they are checked for
form only; the delay-accuracy figures of the deterministic modes (in-process
and split virtual time) are exact and checked against their targets.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # a costly module fixture: the whole module

ROOT = Path(__file__).resolve().parent.parent.parent
BENCHMARKS = (
    "sim_speed",
    "split_speed",
    "realtime_timing",
    "transport_latency",
    "rerun_overhead",
    "delay_accuracy",
    "realtime_vs_rtcheck",
    "transport_realtime",
    "memory_bounded",
    "docker_realtime",  # full mode only (its quick entry says so)
)


@pytest.fixture(scope="module")
def quick_bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    result = subprocess.run(
        [sys.executable, "-m", "wavebed.cli", "bench", "--quick", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return out, json.loads((out / "results.json").read_text()), result.stdout


def test_every_benchmark_ran_and_wrote_its_json(quick_bench):
    out, report, _ = quick_bench
    assert report["mode"] == "quick"
    assert list(report["benchmarks"]) == list(BENCHMARKS)
    for name, entry in report["benchmarks"].items():
        if name in ("rerun_overhead", "docker_realtime") and entry["status"] == "skipped":
            assert entry["note"]  # absent, or no quick mode yet: said so
            continue
        assert entry["status"] == "ok", (name, entry.get("log_tail"))
        assert (out / entry["result_file"]).exists()
        assert entry["figures"], name
        for f in entry["figures"]:
            assert set(f) == {"figure", "value", "unit", "target", "meets"}
            assert f["meets"] in (True, False, None)
            assert f["value"] is None or isinstance(f["value"], bool | int | float)
            if isinstance(f["value"], float):
                assert math.isfinite(f["value"])
            if f["target"] is not None:
                assert f["meets"] is not None, f


def test_machine_and_commit_are_recorded(quick_bench):
    _, report, _ = quick_bench
    m = report["machine"]
    assert m["cpus"] >= 1 and m["python"] and m["platform"]
    assert len(m["load_average_at_start"]) == 3
    assert len(report["git"]["commit"]) == 40


def test_comparisons_are_ratios_from_the_same_run(quick_bench):
    _, report, _ = quick_bench
    units = {
        name: [f for f in e.get("figures", []) if f["unit"] == "ratio"]
        for name, e in report["benchmarks"].items()
    }
    for name in (
        "sim_speed",
        "split_speed",
        "transport_latency",
        "delay_accuracy",
        "realtime_vs_rtcheck",
        "memory_bounded",
    ):
        assert units[name], f"{name} reports no ratio"
        assert all(f["value"] > 0 for f in units[name])


def test_delay_accuracy_is_exact_in_the_deterministic_modes(quick_bench):
    _, report, _ = quick_bench
    rows = report["benchmarks"]["delay_accuracy"]["result"]["rows"]
    modes = {r["mode"] for r in rows}
    assert modes == {"in_process", "split_virtual", "realtime_buffered", "realtime_on_arrival"}
    for r in rows:
        assert r["error_min_ms"] >= -1e-6  # no receiver ever uses a sample early
        if r["mode"] in ("in_process", "split_virtual"):
            assert r["within_one_tick_fraction"] == 1.0
            assert r["error_max_ms"] < 1.0
        if r["mode"] == "split_virtual":
            assert r["equals_in_process_fraction"] == 1.0


def test_markdown_table_has_each_figure_beside_its_target(quick_bench):
    out, _, stdout = quick_bench
    text = (out / "results.md").read_text()
    assert "| benchmark | figure | measured | target | met |" in text
    for name in BENCHMARKS[:-1]:  # docker_realtime has no quick figures
        assert f"| {name} |" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and "figure" not in line]
    assert all(line.count("|") - line.count("\\|") == 6 for line in rows), "stray pipes"
    assert "| >= 50 |" in text  # the in-process speed target
    assert text in stdout
