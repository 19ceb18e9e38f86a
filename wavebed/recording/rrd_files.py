"""A split run's .rrd files: one sink per child, one ``run.rrd`` at the end, the viewer.

With ``save``, each process writes its own part (``robot.rrd``,
``controller.rrd``, ``netem.rrd``, then ``analysis.rrd`` after the merge);
``rerun rrd merge`` joins them into ``DIR/run.rrd``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from wavebed.core.scenario import Scenario
from wavebed.recording.runs import log_analysis

PARTS = ("robot", "controller", "netem", "analysis")


def child_sinks(sink: str, out: Path) -> dict[str, str]:
    """``wavebed run``: the sink of each child; ``save`` gives each its own file."""
    kind = sink.partition("=")[0]
    if kind == "save":
        for part in PARTS:
            (out / f"{part}.rrd").unlink(missing_ok=True)
        return {role: f"save={out / f'{role}.rrd'}" for role in PARTS[:3]}
    if kind == "spawn":  # one viewer for the three
        from wavebed.recording.sinks import spawn_apart

        spawn_apart()
        return dict.fromkeys(PARTS[:3], "connect")
    return dict.fromkeys(PARTS[:3], sink)


def finish_split(sink: str, run: str, scenario: Scenario, out: Path, every: int = 1) -> Path | None:
    """After the merge: log S and its terms (every ``every``-th tick); with ``save``,
    merge the parts into one .rrd."""
    kind, _, arg = sink.partition("=")
    if kind != "save":
        log_analysis("connect" if kind == "spawn" else sink, run, scenario, out, every)
        return None
    log_analysis(f"save={out / 'analysis.rrd'}", run, scenario, out, every)
    parts = [p for p in (out / f"{part}.rrd" for part in PARTS) if p.exists()]
    return merge_rrds(parts, Path(arg) if arg else out / "run.rrd") if parts else None


def open_viewer(path: Path) -> int:
    """``wavebed view``: open a run's .rrd (or every .rrd of a directory) in the viewer."""
    files = [path] if path.is_file() else [path / "run.rrd"]
    if not files[0].exists():
        files = sorted(path.glob("*.rrd"))
    if not files:
        print(f"wavebed view: no .rrd in {path} (run with --rerun save)", file=sys.stderr)
        return 2  # bad input (docs/guide/exit-codes.md)
    from wavebed.recording.sinks import viewer_path

    viewer = viewer_path()
    cmd = [viewer] if viewer else [sys.executable, "-m", "rerun"]
    return subprocess.call([*cmd, *map(str, files)])


def merge_rrds(parts: list[Path], out: Path) -> Path:
    """``rerun rrd merge`` (the CLI shipped with rerun-sdk) into ``out``; parts removed."""
    tmp = out.with_name(f".{out.stem}.partial.rrd")
    cmd = [sys.executable, "-m", "rerun", "rrd", "merge", *map(str, parts), "-o", str(tmp)]
    subprocess.run(cmd, check=True, capture_output=True)
    tmp.replace(out)
    for part in parts:
        part.unlink()
    return out
