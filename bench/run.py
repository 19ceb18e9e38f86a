"""Every benchmark of the project, one command: ``python bench/run.py`` or ``wavebed bench``.

    python bench/run.py [--quick] [--out DIR] [--only a,b]

Runs, each as its own process (so one failing does not stop the others):

- ``sim_speed``: in-process speed, x real time (bench/sim_speed.py);
- ``split_speed``: three processes over Zenoh in virtual time, and the start-up of
  ``wavebed run`` by phase over Zenoh and UDP (bench/split_speed.py);
- ``realtime_timing``: 1 kHz real time, tick lateness and late packets
  (bench/realtime_timing.py; 60 s in full mode);
- ``transport_latency``: one-way latency, Zenoh vs raw UDP (bench/transport_latency.py);
- ``rerun_overhead``: Rerun logging on vs off (bench/rerun_overhead.py, if present;
  in quick mode only if it has a ``--quick``);
- ``delay_accuracy``: effective vs requested delay, with and without the
  playout buffer (bench/delay_accuracy.py; in quick mode its buffered
  real-time figures come from realtime_timing's run);
- ``realtime_vs_rtcheck``: ``wavebed rtcheck`` and 10 live 20 s runs with the
  default options in the same run: node p99 / machine p99, late packets,
  bit identity, spin vs no spin (bench/realtime_vs_rtcheck.py);
- ``transport_realtime``: live runs over Zenoh and over UDP alternately in
  the same run: node p99, late packets, bit identity (bench/transport_realtime.py).
- ``memory_bounded``: peak RSS of ``wavebed sim`` and of the split ``wavebed run``
  for t_end = 1 h vs 20 s, as ratios (bench/memory_bounded.py).

Writes ``DIR/results.json`` (the machine, every benchmark's figures with
their targets, and each script's own JSON) and ``DIR/results.md`` (one
table: each figure beside its target; comparisons as ratios measured in the
same run). DIR is ``bench/`` in full mode (the committed results) and
``bench/quick/`` with ``--quick`` (seconds; the test suite runs it).
Exit status 1 if a benchmark failed to run (a missed target is reported,
not an error). ``--only a,b`` reruns some and keeps the others' results;
each entry records when it ran and the load average then (real-time
figures mean little on a loaded machine).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import clean, figures, markdown

ROOT = Path(__file__).resolve().parent.parent
BENCH = ROOT / "bench"
ORDER = (
    "sim_speed",
    "split_speed",
    "realtime_timing",
    "transport_latency",
    "rerun_overhead",
    "delay_accuracy",
    "realtime_vs_rtcheck",
    "transport_realtime",
    "memory_bounded",
    "docker_realtime",
)


def arguments(name: str, quick: bool, keep: Path) -> list[str] | None:
    """The script's arguments in this mode (None: skip it in this mode)."""
    if name == "sim_speed":
        return ["--repeat", "1", "--t-end", "2", "--substeps", "1,2"] if quick else []
    if name == "split_speed":
        quick_args = ["--t-end", "1", "--scenarios", "paper_fig9", "--repeats", "1"]
        return [*quick_args, "--startup-t-end", "1"] if quick else []
    if name == "realtime_timing":
        return ["--keep", str(keep), *(["--t-end", "1.5"] if quick else [])]
    if name == "transport_latency":
        return ["--quick"] if quick else []
    if name == "rerun_overhead":
        if not quick:
            return []
        helptext = subprocess.run(
            [sys.executable, str(BENCH / f"{name}.py"), "--help"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=120,
        ).stdout
        return ["--quick"] if "--quick" in helptext else None
    if name == "delay_accuracy":
        if not quick:  # its own buffered and on-arrival runs, back to back, as long
            return ["--rt-t-end", "20"]
        reuse = ["--realtime-buffered", str(keep)] if (keep / "summary.json").exists() else []
        return ["--t-end", "1", "--rt-t-end", "1.5", "--scenarios", "paper_fig9", *reuse]
    if name == "transport_realtime":
        return ["--runs", "1", "--t-end", "1.5"] if quick else []
    if name == "realtime_vs_rtcheck":
        quick_args = ["--runs", "1", "--spin-runs", "1", "--t-end", "1.5", "--seconds", "1"]
        return quick_args if quick else []
    if name == "memory_bounded":
        return ["--short", "1", "--long", "5"] if quick else []
    if name == "docker_realtime":  # needs the image (docker/build.sh) and root for the budget
        return None if quick else ["--runs", "5"]
    raise ValueError(name)


def run_one(name: str, quick: bool, out: Path, keep: Path, timeout: float) -> dict[str, Any]:
    """Run one benchmark script; its JSON goes to out/results/<name>.json."""
    script = BENCH / f"{name}.py"
    if not script.exists():
        return {"status": "skipped", "note": f"bench/{name}.py not present yet"}
    args = arguments(name, quick, keep)
    if args is None:
        return {"status": "skipped", "note": "no --quick mode: runs in full mode only"}
    result_file = out / "results" / f"{name}.json"
    cmd = [sys.executable, str(script), *args, "--out", str(result_file)]
    result_file.unlink(missing_ok=True)
    entry: dict[str, Any] = {
        "command": " ".join(["python", f"bench/{name}.py", *args]).replace(str(keep), "RUN_DIR"),
        "started": datetime.now(UTC).isoformat(timespec="seconds"),
        "load_average_at_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "result_file": str(result_file.relative_to(out)),
    }
    began = time.perf_counter()
    # its own session, so a timeout ends the script and every process it started
    proc = subprocess.Popen(
        cmd,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        log, _ = proc.communicate(timeout=timeout)
        why = f"exit {proc.returncode}"
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        log, _ = proc.communicate()
        why = f"timed out after {timeout:g} s"
    entry["wall_s"] = time.perf_counter() - began
    if proc.returncode != 0 or not result_file.exists():
        return {**entry, "status": "failed", "note": why, "log_tail": log[-3000:]}
    result = json.loads(result_file.read_text())
    try:
        rows = figures(name, result)
        note = ""
    except (KeyError, TypeError, ValueError, IndexError) as err:  # a format we do not know
        rows, note = [], f"figures not extracted ({err!r}); see {entry['result_file']}"
    return {**entry, "status": "ok", "note": note, "figures": rows, "result": result}


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    info: dict[str, Any] = {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "cpus_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "load_average_at_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }
    try:
        cpuinfo = Path("/proc/cpuinfo").read_text()
        info["cpu_model"] = next(
            line.split(":", 1)[1].strip() for line in cpuinfo.splitlines() if "model name" in line
        )
        meminfo = Path("/proc/meminfo").read_text().split()
        info["memory_gb"] = round(int(meminfo[meminfo.index("MemTotal:") + 1]) / 1024**2, 1)
    except (OSError, StopIteration, ValueError):
        pass
    packages = {}
    for package in ("numpy", "pin", "eclipse-zenoh", "rerun-sdk", "matplotlib"):
        try:
            packages[package] = version(package)
        except PackageNotFoundError:
            packages[package] = None
    info["packages"] = packages
    return info


def git_state() -> dict[str, Any]:
    def git(*args: str) -> str:
        proc = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)
        return proc.stdout.strip() if proc.returncode == 0 else ""

    return {"commit": git("rev-parse", "HEAD"), "dirty": bool(git("status", "--porcelain"))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="seconds, not minutes")
    parser.add_argument("--out", type=Path, help="default bench/ (full) or bench/quick/")
    parser.add_argument(
        "--only", help="comma-separated benchmark names; the others' results are kept"
    )
    parser.add_argument(
        "--timeout", type=float, default=1800.0, help="s per benchmark (default 1800)"
    )
    args = parser.parse_args(argv)
    out = (args.out or (BENCH / "quick" if args.quick else BENCH)).resolve()
    names = [n for n in ORDER if not args.only or n in args.only.split(",")]
    mode = "quick" if args.quick else "full"
    report: dict[str, Any] = {
        "mode": mode,
        "started": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        "git": git_state(),
        "benchmarks": {},
    }
    previous = out / "results.json"
    if args.only and previous.exists():  # keep the benchmarks not rerun
        old = json.loads(previous.read_text())
        if old.get("mode") == mode:
            kept = {n: e for n, e in old["benchmarks"].items() if n not in names}
            report["benchmarks"] = {n: kept.get(n) for n in ORDER if n in kept or n in names}
    began = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        keep = Path(tmp) / "realtime_run"
        for name in names:
            print(f"bench: {name} ...", file=sys.stderr, flush=True)
            entry = run_one(name, args.quick, out, keep, args.timeout)
            report["benchmarks"][name] = entry
            status = entry["status"] + (f" ({entry['note']})" if entry.get("note") else "")
            print(f"bench: {name}: {status} in {entry.get('wall_s', 0):.1f} s", file=sys.stderr)
    report["wall_s"] = time.perf_counter() - began
    if hasattr(os, "getloadavg"):
        report["machine"]["load_average_at_end"] = list(os.getloadavg())
    out.mkdir(parents=True, exist_ok=True)
    report = clean(report)
    (out / "results.json").write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
    text = markdown(report)
    (out / "results.md").write_text(text)
    print(text)
    print(f"written to {out / 'results.json'} and {out / 'results.md'}")
    failed = [n for n, e in report["benchmarks"].items() if e["status"] == "failed"]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
