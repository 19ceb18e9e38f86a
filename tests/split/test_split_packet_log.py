"""The proxy logs what its links decided (``netem.npz``) and the merge reads it.

The lossy scenario loses, duplicates, jitters and blacks out packets both
ways; the split run's per-tick log and the energy in flight computed from it
must be the in-process run's, bit for bit.
"""

from __future__ import annotations

import json

import numpy as np

from netem.packet_log import TickLog, read_logs
from tests.split.helpers import ROOT, load_signals, run_cli, sim

SCENARIO = ROOT / "scenarios" / "lossy_fig8.toml"
OVERRIDES = ["--set", "t_end=5"]  # the blackout is [4, 4.5) s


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
    logs = read_logs(split / "netem.npz")

    netem = json.loads((split / "netem.json").read_text())["directions"]
    for channel, direction in (("T1", "robot->controller"), ("T2", "controller->robot")):
        copies = logs[channel].arrays()["copies"]
        counts = netem[direction]
        assert (len(copies), int(copies.sum())) == (counts["sent"], counts["forwarded"])
        assert int(np.sum(copies == 0)) == counts["dropped"] > 500  # 20 % loss and a blackout
        sends, _ = logs[channel].delivered()
        assert not np.any((sends >= 4000) & (sends < 4500))  # nothing gets through the blackout
