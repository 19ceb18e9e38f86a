"""Split-process speed and start-up: `wavebed run` (three processes, virtual time)
against `wavebed sim` (one process), and where the wall time of `wavebed run` goes.

    python bench/split_speed.py [--t-end 10] [--scenarios paper_fig6,paper_fig9]
                                [--startup-scenario paper_fig9] [--startup-t-end S]
                                [--repeats 5]
                                [--transports zenoh,udp] [--no-bytecode-cache]
                                [--skip-speed | --skip-startup]

Writes bench/results/split_speed.json.

Speed (issue 3): split virtual time >= 10x real time for a 10 s paper
scenario on a 2-core machine; the split figure is the sides' own loop time
(join and merge excluded) and, beside it, the whole command's wall time.

Start-up (issue 13 item 5): `wavebed run` of a 20 s scenario, figure on, once
per transport and repeat (medians reported, after one warm-up run that is not
counted). Every process marks its phases in $WAVEBED_PHASE_LOG
(wavebed.split.session.console.mark_phase); the phases, in wall-clock s from the
moment this script starts the command:

- ``cli``: the `wavebed run` interpreter, its imports, the scenario loaded and
  checked (the robot model too), until it starts the three nodes;
- ``nodes``: from there until the last node has its transport open (forked
  from `wavebed run`, so no interpreter nor imports of their own: what they
  parse and check, their Zenoh session or socket);
- ``join``: until the proxy has sent START to both sides;
- ``simulation``: the sides' own loop time (the longer of the two; their
  reports' ``wall_time_s``): the compute, not start-up;
- ``finish``: from the end of the sides' loops until every node has exited
  (parts saved, the proxy's last forwarding, the processes' exit);
- ``merge``: the merge, figure.png included;
- ``exit``: `wavebed run`'s own exit.

``startup`` = total wall time - ``simulation`` (target <= 1.5 s). The CPU
seconds of the whole command (all four processes) are beside it: on a loaded
machine they move less than the wall time does. Python's bytecode cache is on
for the command (PYTHONDONTWRITEBYTECODE removed: an installed package has
its .pyc files) unless --no-bytecode-cache.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET_REAL_TIME_FACTOR = 10.0
TARGET_STARTUP_S = 1.5
PHASES = ("cli", "nodes", "join", "simulation", "finish", "merge", "exit")
SIDES = ("robot", "controller")


def run(command: str, scenario: Path, out: Path, t_end: float) -> tuple[dict, float]:
    cmd = [sys.executable, "-m", "wavebed.cli", command, str(scenario), "--out", str(out)]
    cmd += ["--quiet", "--no-figure" if command == "sim" else "--quiet", f"--set=t_end={t_end}"]
    began = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    return json.loads((out / "summary.json").read_text()), time.perf_counter() - began


def measure(name: str, t_end: float) -> dict:
    scenario = ROOT / "scenarios" / f"{name}.toml"
    with tempfile.TemporaryDirectory() as tmp:
        sim, _sim_cmd = run("sim", scenario, Path(tmp) / "sim", t_end)
        split, split_cmd = run("run", scenario, Path(tmp) / "split", t_end)
    return {
        "scenario": name,
        "t_end": t_end,
        "in_process_real_time_factor": sim["real_time_factor"],
        "split_real_time_factor": split["real_time_factor"],
        "split_command_wall_s": split_cmd,
        "split_command_real_time_factor": t_end / split_cmd,
        "in_process_over_split_ratio": sim["real_time_factor"] / split["real_time_factor"],
        "meets_target": split["real_time_factor"] >= TARGET_REAL_TIME_FACTOR,
    }


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def startup_once(
    scenario: Path, transport: str, tmp: Path, cache: bool, t_end: float | None = None
) -> dict:
    """One `wavebed run` (figure on), its phases in wall s, and its CPU s."""
    out, log = tmp / f"run-{transport}", tmp / f"phases-{transport}.log"
    log.unlink(missing_ok=True)
    env = {**os.environ, "WAVEBED_PHASE_LOG": str(log)}
    if cache:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    cmd = [sys.executable, "-m", "wavebed.cli", "run", str(scenario), "--out", str(out)]
    cmd += ["--transport", transport, "--quiet", "--force"]
    cmd += [] if t_end is None else [f"--set=t_end={t_end}"]
    cpu0, began = _children_cpu(), time.time()
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, env=env)
    ended, cpu = time.time(), _children_cpu() - cpu0
    marks: dict[tuple[str, str], tuple[float, float]] = {}
    for line in log.read_text().splitlines():
        wall, proc_cpu, role, phase = line.split()
        marks[(role, phase)] = (float(wall), float(proc_cpu))
    at = {key: wall for key, (wall, _) in marks.items()}
    roles = ("netem", *SIDES)
    reports = {r: json.loads((out / f"{r}.json").read_text()) for r in SIDES}
    simulation = max(reports[r]["wall_time_s"] for r in SIDES)
    ran = max(at[(r, "ran")] for r in SIDES)
    phases = {
        "cli": at[("run", "start")] - began,
        "nodes": max(at[(r, "transport")] for r in roles) - at[("run", "launched")],
        "join": at[("netem", "joined")] - max(at[(r, "transport")] for r in roles),
        "simulation": simulation,
        "finish": at[("run", "children_done")] - ran,
        "merge": at[("run", "merged")] - at[("run", "children_done")],
        "exit": ended - at[("run", "merged")],
    }
    total = ended - began
    return {
        "phases_s": phases,
        "total_s": total,
        "startup_s": total - simulation,
        "cpu_s": cpu,
        "node_startup_cpu_s": {r: marks[(r, "transport")][1] for r in roles},
        "unaccounted_s": total - sum(phases.values()),
    }


def measure_startup(
    name: str, transports: list[str], repeats: int, cache: bool, t_end: float | None = None
) -> dict:
    scenario = ROOT / "scenarios" / f"{name}.toml"
    runs: dict[str, list[dict]] = {t: [] for t in transports}
    with tempfile.TemporaryDirectory() as tmp:
        for transport in transports:
            startup_once(scenario, transport, Path(tmp), cache, t_end)  # warm-up: not counted
        for _ in range(repeats):
            for transport in transports:  # interleaved: both see the same machine
                runs[transport].append(startup_once(scenario, transport, Path(tmp), cache, t_end))
    result = {}
    for transport, rows in runs.items():
        med = {p: statistics.median(r["phases_s"][p] for r in rows) for p in PHASES}
        result[transport] = {
            "median_phases_s": med,
            "median_total_s": statistics.median(r["total_s"] for r in rows),
            "median_startup_s": statistics.median(r["startup_s"] for r in rows),
            "min_startup_s": min(r["startup_s"] for r in rows),
            "median_cpu_s": statistics.median(r["cpu_s"] for r in rows),
            "meets_target": statistics.median(r["startup_s"] for r in rows) <= TARGET_STARTUP_S,
            "runs": rows,
        }
    head = {"scenario": name, "t_end": t_end, "repeats": repeats, "bytecode_cache": cache}
    return {**head, **result}


def print_startup(startup: dict) -> None:
    print(f"\n`wavebed run {startup['scenario']}` (figure on), medians of {startup['repeats']}:")
    transports = [t for t in ("zenoh", "udp") if t in startup]
    print(f"{'phase (wall s)':16}" + "".join(f"{t:>9}" for t in transports))
    for phase in PHASES:
        cells = "".join(f"{startup[t]['median_phases_s'][phase]:9.3f}" for t in transports)
        print(f"{phase:16}{cells}")
    for label, key in (("total", "median_total_s"), ("start-up", "median_startup_s")):
        print(f"{label:16}" + "".join(f"{startup[t][key]:9.3f}" for t in transports))
    print(f"{'cpu s (all)':16}" + "".join(f"{startup[t]['median_cpu_s']:9.3f}" for t in transports))
    print(f"start-up = total - simulation; target <= {TARGET_STARTUP_S} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--scenarios", default="paper_fig6,paper_fig8,paper_fig9")
    parser.add_argument("--startup-scenario", default="paper_fig9", help="a 20 s scenario")
    parser.add_argument("--startup-t-end", type=float, help="default: the scenario's (20 s)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--transports", default="zenoh,udp")
    parser.add_argument("--no-bytecode-cache", action="store_true")
    parser.add_argument("--skip-speed", action="store_true")
    parser.add_argument("--skip-startup", action="store_true")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/split_speed.json")
    args = parser.parse_args()
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
    result: dict = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "load_at_start": load,
        "target_split_real_time_factor": TARGET_REAL_TIME_FACTOR,
        "target_startup_s": TARGET_STARTUP_S,
    }
    if not args.skip_speed:
        rows = [measure(name, args.t_end) for name in args.scenarios.split(",")]
        result["rows"] = rows
        print(
            f"{'scenario':12} {'in-process':>11} {'split':>7} {'ratio':>6}"
            "  (x real time; target split >= 10)"
        )
        for r in rows:
            print(
                f"{r['scenario']:12} {r['in_process_real_time_factor']:11.1f} "
                f"{r['split_real_time_factor']:7.1f} {r['in_process_over_split_ratio']:6.1f}"
            )
    if not args.skip_startup:
        transports = args.transports.split(",")
        cache = not args.no_bytecode_cache
        result["startup"] = measure_startup(
            args.startup_scenario, transports, args.repeats, cache, args.startup_t_end
        )
        print_startup(result["startup"])
    result["load_at_end"] = Path("/proc/loadavg").read_text().split()[:3] if load else []
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"load {' '.join(load)} -> {' '.join(result['load_at_end'])}; written to {args.out}")


if __name__ == "__main__":
    main()
