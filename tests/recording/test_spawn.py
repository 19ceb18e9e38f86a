"""``--rerun spawn``: a real viewer starts (under Xvfb) and shows the run while it runs.

Found: ``rr.spawn`` ignores a call without an enabled recording, so
``wavebed run --rerun spawn`` started no viewer and its three nodes refused to
start ("no Rerun viewer answers"). The viewer is asked what it holds through its
own control API (``rerun.experimental.ViewerClient``), as a person would look.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys

import psutil  # rerun-sdk's dependency
import pytest

from tests.split.helpers import ROOT
from wavebed.recording.sinks import DEFAULT_URL, address, listening, recording_id

FIG9 = ROOT / "scenarios" / "paper_fig9.toml"


@pytest.fixture
def viewer_client():
    """A client of the viewer the test spawns; that viewer is stopped after the test."""
    from rerun.experimental import ViewerClient

    if listening(DEFAULT_URL, 0.1):
        pytest.fail(f"a viewer already listens at {DEFAULT_URL}: this test spawns its own")
    yield lambda: ViewerClient.connect(DEFAULT_URL)
    for viewer in _listening_on(address(DEFAULT_URL)[1]):
        viewer.terminate()
        viewer.wait(timeout=10)


def _listening_on(port: int) -> list[psutil.Process]:
    """The processes listening on TCP ``port`` (the viewer, detached from its spawner)."""
    found = []
    for proc in psutil.process_iter():
        with contextlib.suppress(psutil.Error):
            if any(c.laddr.port == port and c.status == "LISTEN" for c in proc.net_connections()):
                found.append(proc)
    return found


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_run_with_rerun_spawn_starts_a_viewer_that_holds_the_whole_run(
    tmp_path, display, viewer_client
):
    run = "spawned-1"
    cmd = [sys.executable, "-m", "wavebed.cli", "run", str(FIG9), "--out", str(tmp_path)]
    cmd += ["--rerun", "spawn", "--run", run, "--set=t_end=2", "--no-figure", "--quiet"]
    done = subprocess.run(
        cmd, cwd=ROOT, env={**os.environ, "DISPLAY": display}, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Listening for gRPC" not in done.stderr  # the viewer's own log stays out of it
    client = viewer_client()
    state = client.get_state()
    assert state.active_recording == f"Recording:wavebed:{recording_id(run)}"
    tick = next(t for t in state.recordings[0].timelines if t.name == "tick")
    assert tick.start == 0 and tick.end >= 1999  # every tick of the 2 s run
    entities = {e.entity_path for e in client.get_recording_schema().entities}
    for part in ("/robot/joint/2/q", "/controller/energy/power", "/netem/T1/applied"):
        assert part in entities, sorted(entities)  # from each of the three nodes
    assert len(state.views) >= 14  # the default blueprint, not an empty window
