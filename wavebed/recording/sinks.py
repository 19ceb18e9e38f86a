"""Rerun sinks and streams: every process of a run logs into one recording.

Sinks (``--rerun``): ``off``, ``spawn`` (start a viewer, or use the one
running), ``connect[=URL]`` (a viewer's gRPC proxy), ``save[=PATH]`` (an
.rrd per process; ``wavebed run`` merges them into ``DIR/run.rrd``).
Checked before the run (``parse_sink``): ``spawn`` uses the viewer of this
interpreter (the ``rerun`` next to ``sys.executable``, else the one in
PATH) and, with none, says so and saves instead; ``connect`` to an address
where nothing listens is refused within ``PROBE_S`` (one line, exit 2). Every
process uses application id ``wavebed`` and the recording id
``run_hex(run_id_from_name(run))``, so the viewer shows one recording.

Timelines ``tick`` (sequence) and ``time`` (duration, s); the entities and
the default blueprint are in :mod:`wavebed.recording.view`.

Scalars go out as one Arrow record batch per call (one chunk per entity):
~27 µs per entity per call, against ~270 µs for ``send_columns`` on one entity.
"""

from __future__ import annotations

import argparse
import logging
import shutil
import socket
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from wavebed.core.run_id import run_hex, run_id_from_name

log = logging.getLogger(__name__)

if TYPE_CHECKING:
    import rerun as rr

APP_ID = "wavebed"
KINDS = ("off", "spawn", "connect", "save")
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"  # the viewer's default gRPC proxy
PROBE_S = 2.0  # connect: how long to wait for a viewer to answer
_META = {
    b"rerun:kind": b"data",
    b"rerun:component": b"Scalars:scalars",
    b"rerun:component_type": b"rerun.components.Scalar",
    b"rerun:archetype": b"rerun.archetypes.Scalars",
}


def parse_sink(text: str) -> str:
    """Check a ``--rerun`` value (argparse type): off | spawn | connect[=URL] | save[=PATH]."""
    kind, eq, arg = text.partition("=")
    if kind not in KINDS or (eq and not arg) or (eq and kind in ("off", "spawn")):
        raise argparse.ArgumentTypeError(f"{text!r}: use off, spawn, connect[=URL] or save[=PATH]")
    if kind == "spawn" and viewer_path() is None:
        log.warning(
            "wavebed: --rerun spawn: no Rerun viewer next to %s nor in PATH; "
            "saving the recording instead (open it later with `wavebed view DIR`)",
            sys.executable,
        )
        return "save"
    if kind == "connect":
        url = arg or DEFAULT_URL
        if not listening(url, PROBE_S):
            raise argparse.ArgumentTypeError(
                f"connect: no Rerun viewer answers at {url} (start one with `rerun`, "
                "or use --rerun spawn or --rerun save)"
            )
    return text


def viewer_path() -> str | None:
    """The Rerun viewer of this interpreter: the ``rerun`` next to ``sys.executable``
    (a venv's, activated or not), else the one in PATH; None if there is none."""
    beside = Path(sys.executable).with_name("rerun")
    if beside.is_file():
        return str(beside)
    return shutil.which("rerun")


def address(url: str) -> tuple[str, int]:
    """(host, port) of a ``rerun+http://HOST:PORT/proxy`` URL."""
    from urllib.parse import urlsplit

    parts = urlsplit(url.removeprefix("rerun+"))
    return parts.hostname or "127.0.0.1", parts.port or 9876


def listening(url: str, within_s: float) -> bool:
    """Whether something accepts a TCP connection at the URL's address within ``within_s``."""
    host, port = address(url)
    deadline = time.monotonic() + within_s
    while True:
        left = deadline - time.monotonic()
        try:
            with socket.create_connection((host, port), timeout=max(left, 0.05)):
                return True
        except OSError:
            if left <= 0.1:
                return False
            time.sleep(0.1)  # a viewer just spawned may need a moment


def recording_id(run: str) -> str:
    return run_hex(run_id_from_name(run))


def open_stream(sink: str, run: str, default_path: Path) -> rr.RecordingStream | None:
    """A recording stream of ``run`` on ``sink``; None when ``off``."""
    kind, _, arg = sink.partition("=")
    if kind == "off":
        return None
    import rerun as rr

    rec = rr.RecordingStream(APP_ID, recording_id=recording_id(run))
    if kind == "save":
        path = Path(arg) if arg else default_path
        path.parent.mkdir(parents=True, exist_ok=True)
        rec.save(path)
    elif kind == "connect":
        rec.connect_grpc(arg or None)
    else:
        spawn(rec)
    rec.send_recording_name(run)
    return rec


def spawn(rec: rr.RecordingStream | None = None) -> None:
    """Start this interpreter's viewer (or use the one running); ``rec``: stream to it.

    Without ``rec`` a recording of no use is handed to ``rr.spawn``: it ignores
    the call when no recording is enabled (found: ``wavebed run --rerun spawn``
    started no viewer, and its nodes refused to start)."""
    import rerun as rr

    enabled = rec if rec is not None else rr.RecordingStream(APP_ID)
    rr.spawn(connect=rec is not None, recording=enabled, executable_path=viewer_path())


def spawn_apart() -> None:
    """Start the viewer (or find the one running) from a helper interpreter: this one
    then never imports rerun-sdk, whose import starts threads, so ``wavebed run``
    may still fork its nodes (:mod:`wavebed.cli.forked`)."""
    import subprocess

    code = "from wavebed.recording.sinks import spawn; spawn()"
    quiet = subprocess.DEVNULL  # the viewer's own log lines would fill the run's terminal
    subprocess.run([sys.executable, "-c", code], check=True, stdout=quiet, stderr=quiet)


def send_scalars(rec, ticks: np.ndarray, dt: float, columns: dict[str, np.ndarray]) -> None:
    """Scalar series sharing the ticks ``ticks``, one record batch, one chunk per entity."""
    import pyarrow as pa
    import rerun as rr

    ticks = np.asarray(ticks, dtype=np.int64)
    fields = [pa.field("tick", pa.int64()), pa.field("time", pa.duration("ns"))]
    arrays = [pa.array(ticks), pa.array(np.round(ticks * (dt * 1e9)).astype(np.int64))]
    arrays[1] = arrays[1].cast(pa.duration("ns"))
    for path, values in columns.items():
        meta = {**_META, b"rerun:entity_path": path.encode()}
        fields.append(pa.field(f"{path}:Scalars:scalars", pa.float64(), metadata=meta))
        arrays.append(pa.array(np.ascontiguousarray(values, dtype=np.float64)))
    batch = pa.RecordBatch.from_arrays(arrays, schema=pa.schema(fields))
    rr.send_record_batch(batch, recording=rec, index=["tick", "time"])


def close(rec, timeout_s: float = 5.0) -> None:
    """Flush and close every sink (a saved file gets its footer); never hangs on a
    viewer that is not there (gRPC: a warning, the data is dropped)."""
    try:
        rec.flush(timeout_sec=timeout_s)
    except RuntimeError as err:
        print(f"wavebed: rerun: {err}; the recording is incomplete", file=sys.stderr)
    rec.disconnect()


class ScalarBatch:
    """Scalar rows gathered over several windows, sent as one record batch (``send_scalars``)
    per ``flush``: fewer, longer chunks (each chunk costs its own tick and time columns)."""

    def __init__(self, rec, dt: float):
        self.rec, self.dt = rec, dt
        self.ticks: list[np.ndarray] = []
        self.columns: dict[str, list[np.ndarray]] = {}

    def add(self, ticks: np.ndarray, columns: dict[str, np.ndarray]) -> None:
        if len(ticks):
            self.ticks.append(np.asarray(ticks))
            for path, values in columns.items():
                self.columns.setdefault(path, []).append(np.asarray(values))

    def flush(self) -> None:
        if self.ticks:
            cols = {path: np.concatenate(parts) for path, parts in self.columns.items()}
            send_scalars(self.rec, np.concatenate(self.ticks), self.dt, cols)
        self.ticks, self.columns = [], {}


def windows_per_send(sink: str) -> int:
    """Live windows (0.1 s) a logger gathers per send: 10 into a file (chunks of 1 s,
    a smaller .rrd), 1 to a viewer (it updates every 0.1 s)."""
    return 10 if sink.partition("=")[0] == "save" else 1
