"""`wavebed run --transport udp`: the same session over raw UDP (docs/ARCHITECTURE.md "Sessions and
the wire")."""

from __future__ import annotations

import json

import pytest

from tests.reference.record_signal_hashes import OUT, signal_hashes
from tests.split.helpers import ROOT, run_cli

FIG9 = ROOT / "scenarios" / "paper_fig9.toml"
REFERENCE = json.loads(OUT.read_text())  # the hashes tests/test_bit_identity.py holds


@pytest.mark.slow
def test_split_virtual_run_over_udp_is_bit_identical_to_sim(tmp_path):
    out = tmp_path / "udp"
    done = run_cli("run", str(FIG9), "--transport", "udp", "--out", str(out), "--quiet")
    assert done.returncode == 0, done.stdout + done.stderr
    assert signal_hashes(out) == REFERENCE["paper_fig9"]["sim"]
    summary = json.loads((out / "summary.json").read_text())
    for role in ("robot", "controller"):
        assert sum(summary["split"][role]["packets_rejected"].values()) == 0


@pytest.mark.slow
def test_realtime_run_over_udp_finishes_cleanly(tmp_path):
    out = tmp_path / "rt"
    args = ("run", str(FIG9), "--transport", "udp", "--mode", "realtime", "--out", str(out))
    done = run_cli(*args, "--quiet", "--no-figure", "--set", "t_end=2")
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ended_by"] == "finished"
    for role in ("robot", "controller"):
        side = summary["split"][role]
        assert side["ended_by"] == "finished" and side["ticks"] == 2000
        assert sum(side["packets_rejected"].values()) == 0
        assert side["packets_received"] > 1000  # one per tick, less those in flight at the end
    assert json.loads((out / "netem.json").read_text())["ended_by"] == "finished"


@pytest.mark.parametrize("command", ["run", "robot", "netem"])
def test_a_bad_transport_fails_with_one_line(command, tmp_path):
    done = run_cli(command, str(FIG9), "--transport", "tcp", "--out", str(tmp_path))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--transport" in lines[0] and "'tcp'" in lines[0], done.stderr


def test_a_zenoh_endpoint_with_udp_fails_with_one_line(tmp_path):
    args = ("netem", str(FIG9), "--transport", "udp", "--listen", "tcp/127.0.0.1:7447")
    done = run_cli(*args, "--out", str(tmp_path))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "tcp endpoint with --transport udp" in lines[0], done.stderr
