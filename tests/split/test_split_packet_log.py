"""The proxy logs what its links decided (``netem.chunks/``) and the merge reads it.

The lossy scenario loses, duplicates, jitters and blacks out packets both
ways; the split run's per-tick log and the energy in flight computed from it
must be the in-process run's, bit for bit.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from netem.packet_chunks import read_logs
from netem.packet_log import TickLog
from tests.split.helpers import ROOT, load_signals, run_cli, sim
from wavebed.core.scenario_load import load_scenario
from wavebed.split.results.merge import merge_when_complete, proxy_wait_s
from wavebed.split.results.merge_lock import LOCK

SCENARIO = ROOT / "scenarios" / "lossy_fig8.toml"
OVERRIDES = ["--set", "t_end=5"]  # the blackout is [4, 4.5) s


@pytest.mark.slow
def test_split_virtual_run_saves_the_proxy_log_and_merges_it_like_in_process(tmp_path):
    split = tmp_path / "split"
    done = run_cli("run", str(SCENARIO), "--out", str(split), "--quiet", *OVERRIDES)
    assert done.returncode == 0, done.stdout + done.stderr
    expected = sim(SCENARIO, tmp_path / "sim", OVERRIDES)
    got = load_signals(split)
    for channel in ("T1", "T2"):
        for key in TickLog.keys(channel):
            assert got[key].dtype == np.int64 and got[key].tobytes() == expected[key].tobytes()
    assert got["channel_energy"].tobytes() == expected["channel_energy"].tobytes()
    logs = read_logs(split / "netem.chunks")

    netem = json.loads((split / "netem.json").read_text())["directions"]
    for channel, direction in (("T1", "robot->controller"), ("T2", "controller->robot")):
        copies = logs[channel].arrays()["copies"]
        counts = netem[direction]
        assert (len(copies), int(copies.sum())) == (counts["sent"], counts["forwarded"])
        assert int(np.sum(copies == 0)) == counts["dropped"] > 500  # 20 % loss and a blackout
        sends, _ = logs[channel].delivered()
        assert not np.any((sends >= 4000) & (sends < 4500))  # nothing gets through the blackout


@pytest.mark.slow
def test_a_side_that_merges_first_waits_for_the_proxy_log(tmp_path):
    # three nodes started alone (docker): the last side merges, and the real-time
    # proxy saves only once the samples in flight are forwarded, later
    done = run_cli("run", str(SCENARIO), "--out", str(tmp_path), "--quiet", *OVERRIDES)
    assert done.returncode == 0, done.stdout + done.stderr
    scenario = load_scenario(SCENARIO, ["t_end=5"])
    expected = load_signals(tmp_path)["channel_energy"]
    held = tmp_path / "held"
    held.mkdir()
    for name in ("netem.chunks", "netem.json"):
        (tmp_path / name).rename(held / name)
    session = json.loads((tmp_path / "robot.json").read_text())["session"]
    (tmp_path / LOCK).unlink()  # merge the same session again, as its last side would
    merge_when_complete(tmp_path, session, 0.0)  # no wait: the proxy's decisions are unknown
    assert np.isnan(load_signals(tmp_path)["channel_energy"]).all()

    def proxy_saves_later() -> None:
        time.sleep(0.5)
        for name in ("netem.chunks", "netem.json"):  # the proxy's order
            (held / name).rename(tmp_path / name)

    saver = threading.Thread(target=proxy_saves_later)
    saver.start()
    (tmp_path / LOCK).unlink()
    summary = merge_when_complete(tmp_path, session, proxy_wait_s(scenario))
    saver.join()
    assert summary is not None and summary["network"]["T1"]["sent"] == 5000
    assert load_signals(tmp_path)["channel_energy"].tobytes() == expected.tobytes()
