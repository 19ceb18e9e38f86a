"""Rerun recordings: every process of a run logs into one recording.

Sinks (``--rerun``): ``off``, ``spawn`` (start a viewer, or use the one
running), ``connect[=URL]`` (a viewer's gRPC proxy), ``save[=PATH]`` (an
.rrd per process; ``wavebed run`` merges them into ``DIR/run.rrd``). Every
process uses application id ``wavebed`` and the recording id
``run_hex(run_id_from_name(run))``, so the viewer shows one recording.

Timelines ``tick`` (sequence) and ``time`` (duration, s); the entities and
the default blueprint are in ``wavebed.recording_view``.

Scalars go out as one Arrow record batch per call (one chunk per entity):
~27 µs per entity per call, against ~270 µs for ``send_columns`` on one entity.
The side nodes send their new rows every ``WINDOW`` ticks; in real time the
work is split into small jobs, at most one per tick, so no tick runs late.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from wavebed.core.resolved import ResolvedScenario
from wavebed.core.run import effective_delay, run_hex, run_id_from_name
from wavebed.core.scenario import Scenario

if TYPE_CHECKING:
    import pinocchio as pin
    import rerun as rr

APP_ID = "wavebed"
KINDS = ("off", "spawn", "connect", "save")
WINDOW = 100  # ticks per send (100 ms at 1 kHz)
GROUP = 4  # entities per real-time job (~130 µs: ~40 µs a call + ~25 µs an entity)
LATE_S = 0.2e-3  # real time: a tick that started this late does no Rerun work...
BACKLOG = 200  # ... unless this many jobs wait (about 20 windows)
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


def log_sim(sink: str, run: str, resolved: ResolvedScenario, out: Path) -> None:
    """``wavebed sim``: the whole run from ``out/signals.npz``, in column batches."""
    rec = open_stream(sink, run, out / "run.rrd")
    if rec is None:
        return
    from robot_side.robots import load_model
    from wavebed.recording import view

    scenario, model = resolved.scenario, load_model(resolved.scenario.robot.urdf)  # the 3D arm

    with np.load(out / "signals.npz") as data:
        sig = {k: data[k] for k in data.files}
    rows = len(sig["t"])
    arm = view.send_layout(rec, resolved, model)
    cols = view.robot_columns(sig) | view.controller_columns(sig, resolved)
    cols |= {"/netem/T1/requested": sig["T1"], "/netem/T2/requested": sig["T2"]}
    send_scalars(rec, np.arange(rows), scenario.dt, cols | view.analysis_columns(sig))
    at = view.arm_ticks(0, rows, scenario.dt)
    arm.send(rec, at, scenario.dt, sig["q"][at])
    close(rec)


def log_analysis(sink: str, run: str, scenario: Scenario, out: Path) -> None:
    """After a split run's merge: S and its terms from ``out/signals.npz``."""
    from wavebed.recording.view import analysis_columns

    if not (out / "signals.npz").exists():
        return
    rec = open_stream(sink, run, out / "analysis.rrd")
    if rec is None:
        return
    with np.load(out / "signals.npz") as data:
        sig = {k: data[k] for k in ("S", "spring_energy", "channel_energy")}
    send_scalars(rec, np.arange(len(sig["S"])), scenario.dt, analysis_columns(sig))
    close(rec)


def close(rec, timeout_s: float = 5.0) -> None:
    """Flush and close every sink (a saved file gets its footer); never hangs on a
    viewer that is not there (gRPC: a warning, the data is dropped)."""
    try:
        rec.flush(timeout_sec=timeout_s)
    except RuntimeError as err:
        print(f"wavebed: rerun: {err}; the recording is incomplete", file=sys.stderr)
    rec.disconnect()


class SideRecorder:
    """A side node's live log: ``poll(node)`` at each I/O edge, ``close(node)`` at the end."""

    def __init__(
        self, rec, role: str, resolved: ResolvedScenario, model: pin.Model, realtime: bool
    ):
        self.rec, self.role, self.resolved = rec, role, resolved
        self.dt = resolved.scenario.dt
        self.drain = not realtime  # virtual time: send at once; real time: one job per tick
        self.sent = 0
        self.jobs: list = []
        from wavebed.recording import view as recording_view

        self.view = recording_view
        self.arm = recording_view.send_layout(rec, resolved, model) if role == "robot" else None
        zero = {f"/{role}/packets/{k}": np.zeros(1) for k in ("received", "late", "rejected")}
        send_scalars(rec, np.zeros(1), self.dt, zero)  # also warms up the Arrow path

    def poll(self, node) -> None:
        if not self.drain:  # real time: one job per tick, none in a tick that started late
            if node.lateness[node.log.rows - 1] > LATE_S and len(self.jobs) < BACKLOG:
                return
            if self.jobs:
                self.jobs.pop(0)()
                return
        if node.log.rows - self.sent >= WINDOW:
            self._queue(node, node.log.rows)
        while self.drain and self.jobs:
            self.jobs.pop(0)()

    def close(self, node) -> None:
        rows = min(node.log.rows, node.stop_at)
        if rows > self.sent:
            self._queue(node, rows)
        while self.jobs:  # a job may queue more (the arm's sends)
            self.jobs.pop(0)()
        close(self.rec)

    def _queue(self, node, stop: int) -> None:
        first, self.sent, dt = self.sent, stop, self.dt
        sig = {k: v[first:stop] for k, v in node.log.arrays().items()}
        ticks = np.arange(first, stop)
        effective = effective_delay(node.used[first:stop], dt, first)
        if self.role == "robot":
            sig["T2_effective"] = effective
            cols = self.view.robot_columns(sig)
        else:
            sig["T1_effective"] = effective
            cols = self.view.controller_columns(sig, self.resolved)
        items = list(cols.items())
        for i in range(0, len(items), GROUP):
            self.jobs.append(partial(send_scalars, self.rec, ticks, dt, dict(items[i : i + GROUP])))
        stats = node.stats
        counts = {"received": stats.received, "late": stats.late}
        counts["rejected"] = sum(dict(stats.rejected).values())
        counters = {f"/{self.role}/packets/{k}": np.array([v], float) for k, v in counts.items()}
        self.jobs.append(partial(send_scalars, self.rec, ticks[-1:], dt, counters))
        if self.arm is not None:
            at = self.view.arm_ticks(first, stop, dt)
            self.jobs.append(partial(self._arm, at, sig["q"][at - first]))

    def _arm(self, ticks: np.ndarray, q: np.ndarray) -> None:
        """Forward kinematics and the column batches (one job); their sends (one job each)."""
        assert self.arm is not None
        sends = [partial(self.rec.send_columns, *b) for b in self.arm.batches(ticks, self.dt, q)]
        self.jobs[:0] = sends


class ProxyRecorder:
    """The proxy's log: per packet its release tick and delay; the counters. In real
    time the sends are jobs too, one per stamped packet, so no forward waits long."""

    def __init__(self, rec, scenario: Scenario, proxy, delay_of: dict[str, str], realtime: bool):
        self.rec, self.scenario, self.proxy = rec, scenario, proxy
        self.pending: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        self.count = 0
        self.delay_of, self.drain = delay_of, not realtime
        self.jobs: list = []
        for role, direction in proxy.directions.items():
            direction.on_stamp = partial(self.stamped, role)

    def stamped(self, role: str, sends, releases) -> None:
        self.pending.setdefault(role, []).append((np.array(sends), np.array(releases)))
        self.count += len(releases)
        if self.jobs and not self.drain:
            self.jobs.pop(0)()
        elif self.count >= WINDOW:
            self._queue()
        while self.drain and self.jobs:
            self.jobs.pop(0)()

    def _queue(self) -> None:
        from wavebed.analysis.metrics import requested_delays

        dt, report = self.scenario.dt, self.proxy.report()["directions"]
        for role, parts in self.pending.items():
            ch = self.delay_of[role]
            sends, releases = (np.concatenate(x).astype(np.int64) for x in zip(*parts, strict=True))
            if not releases.size:
                continue
            requested = requested_delays(self.scenario, releases * dt)[ch]
            applied = (releases - sends) * dt
            cols = {f"/netem/{ch}/requested": requested, f"/netem/{ch}/applied": applied}
            self.jobs.append(partial(send_scalars, self.rec, releases, dt, cols))
            counters = next(v for k, v in report.items() if k.startswith(f"{role}->"))
            counts = {
                f"/netem/{ch}/packets/{k}": np.array([float(v)])
                for k, v in counters.items()
                if isinstance(v, int) and not k.endswith("_ticks")
            }
            self.jobs.append(partial(send_scalars, self.rec, releases[-1:], dt, counts))
        self.pending.clear()
        self.count = 0

    def close(self) -> None:
        self._queue()
        while self.jobs:
            self.jobs.pop(0)()
        close(self.rec)


def side_recorder(role: str, resolved: ResolvedScenario, options) -> SideRecorder | None:
    """The live log of a side node (``options``: NodeOptions); None when off."""
    rec = open_stream(options.rerun, options.run, options.out / f"{role}.rrd")
    if rec is None:
        return None
    from robot_side.robots import load_model

    model = load_model(resolved.scenario.robot.urdf)  # the 3D arm
    return SideRecorder(rec, role, resolved, model, options.mode == "realtime")


def proxy_recorder(
    proxy, scenario: Scenario, options, delay_of: dict[str, str]
) -> ProxyRecorder | None:
    rec = open_stream(options.rerun, options.run, options.out / "netem.rrd")
    if rec is None:
        return None
    return ProxyRecorder(rec, scenario, proxy, delay_of, options.mode == "realtime")


PARTS = ("robot", "controller", "netem", "analysis")


def child_sinks(sink: str, out: Path) -> dict[str, str]:
    """``wavebed run``: the sink of each child; ``save`` gives each its own file."""
    kind = sink.partition("=")[0]
    if kind == "save":
        for part in PARTS:
            (out / f"{part}.rrd").unlink(missing_ok=True)
        return {role: f"save={out / f'{role}.rrd'}" for role in PARTS[:3]}
    if kind == "spawn":  # one viewer for the three
        import rerun as rr

        rr.spawn(connect=False)
        return dict.fromkeys(PARTS[:3], "connect")
    return dict.fromkeys(PARTS[:3], sink)


def finish_split(sink: str, run: str, scenario: Scenario, out: Path) -> Path | None:
    """After the merge: log S and its terms; with ``save``, merge the parts into one .rrd."""
    kind, _, arg = sink.partition("=")
    if kind != "save":
        log_analysis("connect" if kind == "spawn" else sink, run, scenario, out)
        return None
    log_analysis(f"save={out / 'analysis.rrd'}", run, scenario, out)
    parts = [p for p in (out / f"{part}.rrd" for part in PARTS) if p.exists()]
    return merge_rrds(parts, Path(arg) if arg else out / "run.rrd") if parts else None


def view(path: Path) -> int:
    """``wavebed view``: open a run's .rrd (or every .rrd of a directory) in the viewer."""
    files = [path] if path.is_file() else [path / "run.rrd"]
    if not files[0].exists():
        files = sorted(path.glob("*.rrd"))
    if not files:
        print(f"wavebed view: no .rrd in {path} (run with --rerun save)", file=sys.stderr)
        return 1
    return subprocess.call([sys.executable, "-m", "rerun", *map(str, files)])


def merge_rrds(parts: list[Path], out: Path) -> Path:
    """``rerun rrd merge`` (the CLI shipped with rerun-sdk) into ``out``; parts removed."""
    tmp = out.with_name(f".{out.stem}.partial.rrd")
    cmd = [sys.executable, "-m", "rerun", "rrd", "merge", *map(str, parts), "-o", str(tmp)]
    subprocess.run(cmd, check=True, capture_output=True)
    tmp.replace(out)
    for part in parts:
        part.unlink()
    return out
