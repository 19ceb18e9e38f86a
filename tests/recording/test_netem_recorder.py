"""The proxy's recorder reads the links' packet logs; no method is replaced.

A real ``Direction`` of the proxy stamps frames over a lossy link; the
recorder, registered with ``Direction.watch``, hands the packets to a real
logger process, which writes a real .rrd that is read back and compared with
the link's own log and counters.
"""

from __future__ import annotations

import numpy as np
import pytest

from netem.link import Link
from tests.recording.rrd_helpers import read_rrd
from wavebed.core.scenario_load import scenario_from_dict
from wavebed.recording.live import LivePipe
from wavebed.recording.netem_recorder import NetemRecorder
from wavebed.split.proxy.direction import DELAY_OF, Direction

IMPAIRED = {"loss": 0.2, "duplicate": 0.05, "jitter": 0.003}
PACKETS = 3000


@pytest.mark.slow
@pytest.mark.parametrize("realtime", [False, True])
def test_recorder_logs_every_stamped_packet_from_the_link_log(tmp_path, realtime):
    scenario = scenario_from_dict(
        {"controller": {"qd": [0.4, 0.5, 0.3]}, "impairments": {"T1": IMPAIRED, "T2": IMPAIRED}}
    )
    directions = {role: Direction(Link.for_channel(scenario, ch)) for role, ch in DELAY_OF.items()}
    path = tmp_path / "netem.rrd"
    spec = ("netem", scenario, f"save={path}", "recorder-test", path, 1)
    recorder = NetemRecorder(LivePipe(spec, realtime), directions, DELAY_OF)
    assert not {"releases", "stamp_block"} & set(vars(directions["robot"]))  # nothing patched
    for tick in range(PACKETS):
        for role in ("robot", "controller"):
            directions[role].releases(tick)
    assert recorder.close().dropped == 0
    got = read_rrd(path)
    for role, channel in DELAY_OF.items():
        log = directions[role].link.log
        sends, releases = log.delivered()
        ticks, applied = got.series(f"/netem/{channel}/applied")
        assert np.array_equal(ticks, np.sort(releases))
        assert sorted(np.round(applied / scenario.dt).astype(int)) == sorted(releases - sends)
        counters = directions[role].counters()
        for name in ("sent", "forwarded", "dropped", "duplicated", "reordered"):
            at, values = got.series(f"/netem/{channel}/packets/{name}")
            assert at[-1] == PACKETS - 1 and values[-1] == counters[name], (channel, name)
        assert counters["sent"] == PACKETS and counters["dropped"] > 0.1 * PACKETS
