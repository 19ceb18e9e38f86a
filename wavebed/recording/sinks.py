"""Rerun sinks and streams: every process of a run logs into one recording.

Sinks (``--rerun``): ``off``, ``spawn`` (start a viewer, or use the one
running), ``connect[=URL]`` (a viewer's gRPC proxy), ``save[=PATH]`` (an
.rrd per process; ``wavebed run`` merges them into ``DIR/run.rrd``). Every
process uses application id ``wavebed`` and the recording id
``run_hex(run_id_from_name(run))``, so the viewer shows one recording.

Timelines ``tick`` (sequence) and ``time`` (duration, s); the entities and
the default blueprint are in :mod:`wavebed.recording.view`.

Scalars go out as one Arrow record batch per call (one chunk per entity):
~27 µs per entity per call, against ~270 µs for ``send_columns`` on one entity.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from wavebed.core.run import run_hex, run_id_from_name

if TYPE_CHECKING:
    import rerun as rr

APP_ID = "wavebed"
KINDS = ("off", "spawn", "connect", "save")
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
    return text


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
        rec.spawn()
    rec.send_recording_name(run)
    return rec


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
