"""Split runs with `--rerun save`: three processes, one recording.

`wavebed run` gives each child its own .rrd, then merges them (and the
storage function it computes after the merge) into DIR/run.rrd with the
`rerun rrd merge` CLI. Read back with rerun's RrdReader; nothing is mocked.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.recording.rrd_helpers import read_rrd
from tests.split.helpers import ROOT, load_signals, run_cli
from wavebed.core.run_id import run_hex, run_id_from_name

SCENARIO = ROOT / "scenarios" / "paper_fig9.toml"
PROXY_ONLY = ("/netem/T1/applied", "/netem/T2/applied", "/netem/T1/packets/forwarded")


@pytest.mark.slow
@pytest.mark.parametrize(("mode", "t_end"), [("virtual", 3.0), ("realtime", 2.0)])
def test_split_run_merges_robot_controller_and_proxy_into_one_recording(tmp_path, mode, t_end):
    run = f"rerun-test-{mode}"
    done = run_cli(
        "run",
        str(SCENARIO),
        "--mode",
        mode,
        "--run",
        run,
        "--out",
        str(tmp_path),
        "--quiet",
        "--rerun",
        "save",
        "--set",
        f"t_end={t_end}",
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert sorted(p.name for p in tmp_path.glob("*.rrd")) == ["run.rrd"]  # parts merged
    rec = read_rrd(tmp_path / "run.rrd")
    # one recording: the run's id, from all three processes (and the merge's analysis)
    assert [(r.application_id, r.recording_id) for r in rec.recordings] == [
        ("wavebed", run_hex(run_id_from_name(run)))
    ]
    assert len(rec.blueprints) == 1  # sent by the robot node only
    for entity in ("/robot/joint/0/q", "/controller/joint/0/uc", *PROXY_ONLY, "/energy/S"):
        assert entity in rec.rows, entity
    sig = load_signals(tmp_path)
    ticks = round(t_end / 0.001)
    for j in range(3):
        got_ticks, values = rec.series(f"/robot/joint/{j}/q")
        assert np.array_equal(got_ticks, np.arange(ticks))
        assert values.tobytes() == sig["q"][:, j].tobytes()
    for entity, expected in {
        "/controller/joint/1/z2": sig["z2"][:, 1],
        "/controller/T1_effective": sig["T1_effective"],
        "/robot/T2_effective": sig["T2_effective"],
        "/energy/S": sig["S"],
    }.items():
        np.testing.assert_array_equal(rec.series(entity)[1], expected, err_msg=entity)
    # the proxy: one row per forwarded packet; the requested delay is (38)'s T1(t) at release
    release, requested = rec.series("/netem/T1/requested")
    _, applied = rec.series("/netem/T1/applied")
    assert len(release) > 0.8 * ticks
    assert np.all(applied >= requested - 1e-12)  # released at the first tick after t − T(t)
    assert np.all(applied - requested < 2e-3)  # ... so within two ticks of T(r)
    assert rec.rows["/robot/arm/joints/elbow"] == ticks // 20  # the URDF arm, 50 Hz
