"""Rerun recordings of a run (docs/ARCHITECTURE.md "Rerun").

- :mod:`.sinks`: ``--rerun`` sinks, one recording per run, scalar batches
- :mod:`.live`: the logger process off the control loop, and the pipe that feeds it
- :mod:`.side_recorder`: a side node's live log
- :mod:`.netem_recorder`: the proxy's live log, from its links' packet logs
- :mod:`.packets`: the netem entities (per packet; counters), every mode
- :mod:`.runs`: a finished run from ``signals.npz`` (``wavebed sim``; the analysis)
- :mod:`.rrd_files`: a split run's .rrd parts, their merge, the viewer
- :mod:`.view`: entity names, the default blueprint, the 3D arm

The entry points the CLI and the nodes call are re-exported here; none of
them imports rerun until a sink is opened.
"""

from wavebed.recording.netem_recorder import proxy_recorder
from wavebed.recording.rrd_files import child_sinks, finish_split, open_viewer
from wavebed.recording.runs import log_analysis, log_sim
from wavebed.recording.side_recorder import side_recorder
from wavebed.recording.sinks import parse_sink, recording_id

__all__ = [
    "child_sinks",
    "finish_split",
    "log_analysis",
    "log_sim",
    "open_viewer",
    "parse_sink",
    "proxy_recorder",
    "recording_id",
    "side_recorder",
]
