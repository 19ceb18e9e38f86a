"""bench/transport_latency.py --quick runs in seconds and writes well-formed JSON."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # a costly module fixture: the whole module

ROOT = Path(__file__).resolve().parent.parent.parent
BENCH = ROOT / "bench" / "transport_latency.py"


def test_quick_transport_latency_bench_reports_every_backend(tmp_path):
    out = tmp_path / "latency.json"
    result = subprocess.run(
        [sys.executable, str(BENCH), "--quick", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads(out.read_text())
    assert report["environment"]["count"] == 300
    assert {"zenoh", "zenoh_poll", "zenoh_spin", "udp"} == set(report["backends"])
    for name, backend in report["backends"].items():
        one_way, rtt = backend["one_way_us"], backend["rtt_us"]
        assert 0 < one_way["p50"] <= one_way["p90"] <= one_way["p99"] <= one_way["max"], name
        assert rtt["p50"] == 2 * one_way["p50"], name
        assert backend["samples"] + backend["lost"] == 300, name
        assert backend["message_bytes"] == 96, name
    assert "one-way latency" in result.stdout
