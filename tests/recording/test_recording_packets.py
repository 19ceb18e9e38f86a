"""In-process runs log the proxy's per-packet entities, from the links' log.

`wavebed sim --rerun save` writes `/netem/<ch>/requested|applied` per
delivered packet (at its release tick) and `/netem/<ch>/packets/<counter>`,
as the split proxy does live; read back with rerun's own ``RrdReader``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from netem.packet_log import TickLog
from tests.recording.rrd_helpers import read_rrd
from wavebed.cli import commands as cli

DT = 0.001
COUNTERS = ("sent", "forwarded", "dropped", "duplicated", "reordered")


def _sim(out, scenario, t_end):
    args = ["sim", str(scenario), "--out", str(out), "--quiet", "--no-figure", "--rerun=save"]
    assert cli.main([*args, "--set", f"t_end={t_end}"]) == 0
    with np.load(out / "signals.npz") as data:
        sig = {k: data[k] for k in data.files}
    summary = json.loads((out / "summary.json").read_text())
    return read_rrd(out / "run.rrd"), sig, summary


@pytest.fixture(scope="module")
def lossy(tmp_path_factory, scenarios_dir):
    # 5 s: past the blackout [4, 4.5) s of both channels
    return _sim(tmp_path_factory.mktemp("lossy"), scenarios_dir / "lossy_fig8.toml", 5.0)


@pytest.mark.parametrize("channel", ["T1", "T2"])
def test_sim_logs_one_row_per_delivered_copy_and_none_for_a_lost_packet(lossy, channel):
    rec, _, summary = lossy
    network = summary["network"][channel]
    release, applied = rec.series(f"/netem/{channel}/applied")
    assert len(release) == network["forwarded"] < network["sent"] == 5000
    sent_at = release - np.round(applied / DT).astype(np.int64)
    assert not np.any((sent_at >= 4000) & (sent_at < 4500))  # the blackout loses them all
    assert np.sum(sent_at < 4000) < 0.85 * 4000  # 20 % loss and bursts before it


@pytest.mark.parametrize("channel", ["T1", "T2"])
def test_sim_packets_are_those_of_the_link_log_in_signals_npz(lossy, channel):
    rec, sig, _ = lossy
    sends, releases = TickLog.from_signals(sig, channel).delivered()
    got_release, applied = rec.series(f"/netem/{channel}/applied")
    assert np.array_equal(got_release, np.sort(releases))
    np.testing.assert_allclose(np.sort(applied), np.sort((releases - sends) * DT), rtol=1e-12)
    # requested: the scenario's T(t) at the release tick, as signals.npz has it per tick
    ticks, requested = rec.series(f"/netem/{channel}/requested")
    inside = ticks < len(sig[channel])
    np.testing.assert_array_equal(requested[inside], sig[channel][ticks[inside]])


def test_sim_counters_end_at_the_summary_network_counts(lossy):
    rec, _, summary = lossy
    for channel in ("T1", "T2"):
        network = summary["network"][channel]
        for name in COUNTERS:
            ticks, values = rec.series(f"/netem/{channel}/packets/{name}")
            assert ticks[-1] == 4999 and values[-1] == network[name], (channel, name)
            assert np.all(np.diff(values) >= 0)  # counters only grow
        assert network["dropped"] > 500 and network["duplicated"] > 0
        assert network["reordered"] > 0  # 2 ms jitter at one packet a tick


def test_sim_without_impairments_delivers_every_packet_once(tmp_path, scenarios_dir):
    rec, _, _ = _sim(tmp_path, scenarios_dir / "paper_fig8.toml", 1.0)
    for channel in ("T1", "T2"):
        release, applied = rec.series(f"/netem/{channel}/applied")
        assert len(release) == 1000
        _, forwarded = rec.series(f"/netem/{channel}/packets/forwarded")
        _, dropped = rec.series(f"/netem/{channel}/packets/dropped")
        assert forwarded[-1] == 1000 and dropped[-1] == 0
        # (37): T in [0.05, 0.25] s, and the release rule adds less than a tick
        assert applied.min() >= 0.05 - 1e-12 and applied.max() < 0.25 + DT
