"""Live runs against the machine's own timer jitter, measured in the same run.

    python bench/realtime_vs_rtcheck.py [--runs 10] [--t-end 20] [--seconds 10]
                                        [--spin-runs 3] [--scenario paper_fig9] [--out FILE]

1. ``wavebed rtcheck SCENARIO --seconds S``: the nodes' TickClock loop alone
   under the nodes' scheduling, then cyclictest (the machine's p99);
2. ``wavebed sim`` of the scenario: the virtual-time reference;
3. ``--runs`` live runs ``wavebed run SCENARIO --mode realtime`` with the
   default options (SCHED_FIFO where permitted, the default margin, spin
   300 µs), each compared bit for bit (q, qdot, tau_s) with the reference;
4. ``--spin-runs`` more with ``--spin 0`` (sleep only): does the busy spin
   still pay under SCHED_FIFO with three processes on the cores?

Targets on a quiet machine of the CI class: each run's tick lateness p99
(the worse side) <= 2 x the loop's p99 + 100 µs, i.e. the ratio node p99 /
loop p99 <= 2 + 100 µs / loop p99; >= 90 % of the runs with 0 late packets
and bit-identical to virtual time. Each run records the load average at its
start: on a loaded machine the figures are counted and reported, not hidden.
Writes bench/results/realtime_vs_rtcheck.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path
from statistics import median
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
COMPARED = ("q", "qdot", "tau_s")  # as tests/test_bit_identity.py
TARGETS = {"p99_factor": 2.0, "p99_plus_us": 100.0, "clean_run_fraction": 0.9}
SIDES = ("robot", "controller")


def wavebed(*args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "wavebed.cli", *args]
    return subprocess.run(
        cmd, cwd=ROOT, check=True, capture_output=True, text=True, timeout=timeout
    )


def signals(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "signals.npz") as data:
        return {k: data[k] for k in COMPARED}


def live_run(scenario: Path, t_end: float, out: Path, reference: dict, extra: list[str]) -> dict:
    """One real-time run: per side timing and late packets, scheduling, bit identity."""
    load = os.getloadavg()[0]
    wavebed(
        "run",
        str(scenario),
        "--mode",
        "realtime",
        "--quiet",
        f"--set=t_end={t_end}",
        "--out",
        str(out),
        *extra,
    )
    return read_run(out, reference, extra, load)


def read_run(out: Path, reference: dict, options: list[str], load: float) -> dict:
    """A finished live run's figures (also bench/docker_realtime.py's)."""
    split = json.loads((out / "summary.json").read_text())["split"]
    got = signals(out)
    sides = {
        role: {**split[role]["timing"], "packets_late": split[role]["packets_late"]}
        for role in SIDES
    }
    return {
        "options": options,
        "load_average_1min_at_start": load,
        "sides": sides,
        "node_lateness_p99_us": max(s["lateness_p99_us"] for s in sides.values()),
        "within_0.5ms_fraction": min(s["within_0.5ms_fraction"] for s in sides.values()),
        "packets_late": sum(s["packets_late"] for s in sides.values()),
        "deadline_misses": sum(s["deadline_misses"] for s in sides.values()),
        "equals_virtual_time": all(
            got[k].shape == reference[k].shape and got[k].tobytes() == reference[k].tobytes()
            for k in COMPARED
        ),
        "scheduling": {r: split[r]["scheduling"]["policy"] for r in (*SIDES, "netem")},
        # each loop thread's CPU as a share of a core (what a real-time budget must hold)
        "loop_cpu_share": {
            **{r: split[r]["timing"].get("loop_cpu_share") for r in SIDES},
            "netem": split["netem"].get("loop", {}).get("loop_cpu_share"),
        },
        "rt_budget_share": {
            r: split[r]["scheduling"].get("rt_budget_share") for r in (*SIDES, "netem")
        },
        "margin_s": split["netem"]["margin_s"],
    }


def ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def summarise(check: dict, runs: list[dict], spin_runs: list[dict]) -> dict[str, Any]:
    loop_p99 = check["loop"]["lateness_p99_us"]
    cyclic_p99 = check["cyclictest"].get("latency_p99_us")
    bound_us = TARGETS["p99_factor"] * loop_p99 + TARGETS["p99_plus_us"]
    worst = max(r["node_lateness_p99_us"] for r in runs)
    clean = [r for r in runs if r["packets_late"] == 0 and r["equals_virtual_time"]]
    spin_p99 = median(r["node_lateness_p99_us"] for r in runs)
    summary: dict[str, Any] = {
        "machine_loop_p99_us": loop_p99,
        "machine_cyclictest_p99_us": cyclic_p99,
        "node_p99_bound_us": bound_us,
        "worst_node_p99_us": worst,
        "worst_node_p99_over_loop_p99": ratio(worst, loop_p99),
        "target_ratio": ratio(bound_us, loop_p99),
        "median_node_p99_over_loop_p99": ratio(spin_p99, loop_p99),
        "median_node_p99_over_cyclictest_p99": ratio(spin_p99, cyclic_p99),
        "runs_within_p99_bound": sum(r["node_lateness_p99_us"] <= bound_us for r in runs),
        "runs": len(runs),
        "clean_runs": len(clean),
        "clean_run_fraction": len(clean) / len(runs),
        "packets_late_all_runs": sum(r["packets_late"] for r in runs),
        "worst_within_0.5ms_fraction": min(r["within_0.5ms_fraction"] for r in runs),
        "runs_under_fifo": sum(set(r["scheduling"].values()) == {"SCHED_FIFO"} for r in runs),
    }
    if spin_runs:
        no_spin_p99 = median(r["node_lateness_p99_us"] for r in spin_runs)
        summary |= {
            "median_node_p99_spin_us": spin_p99,
            "median_node_p99_no_spin_us": no_spin_p99,
            "no_spin_over_spin_p99": ratio(no_spin_p99, spin_p99),
            "packets_late_no_spin_runs": sum(r["packets_late"] for r in spin_runs),
            "clean_no_spin_runs": sum(
                r["packets_late"] == 0 and r["equals_virtual_time"] for r in spin_runs
            ),
        }
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="live runs, default options")
    parser.add_argument("--spin-runs", type=int, default=3, help="live runs with --spin 0")
    parser.add_argument("--t-end", type=float, default=20.0, help="s per live run")
    parser.add_argument("--seconds", type=float, default=10.0, help="s of each rtcheck loop")
    parser.add_argument("--scenario", default="paper_fig9")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/realtime_vs_rtcheck.json")
    args = parser.parse_args()
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    scenario = ROOT / "scenarios" / f"{args.scenario}.toml"
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        wavebed(
            "rtcheck",
            str(scenario),
            "--seconds",
            str(args.seconds),
            "--json",
            str(work / "rtcheck.json"),
        )
        check = json.loads((work / "rtcheck.json").read_text())
        wavebed(
            "sim",
            str(scenario),
            "--quiet",
            "--no-figure",
            f"--set=t_end={args.t_end}",
            "--out",
            str(work / "virtual"),
        )
        reference = signals(work / "virtual")
        runs, spin_runs = [], []
        for i in range(args.runs):
            runs.append(live_run(scenario, args.t_end, work / f"rt{i}", reference, []))
            say_run(f"run {i + 1}/{args.runs}", runs[-1])
        for i in range(args.spin_runs):
            spin_runs.append(
                live_run(scenario, args.t_end, work / f"nospin{i}", reference, ["--spin", "0"])
            )
            say_run(f"--spin 0 run {i + 1}/{args.spin_runs}", spin_runs[-1])
    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "scenario": args.scenario,
        "t_end": args.t_end,
        "targets": TARGETS,
        "rtcheck": check,
        "runs": runs,
        "spin_0_runs": spin_runs,
        "summary": summarise(check, runs, spin_runs),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    s = result["summary"]
    print(
        f"machine loop p99 {s['machine_loop_p99_us']:.0f} µs, worst node p99 "
        f"{s['worst_node_p99_us']:.0f} µs (bound {s['node_p99_bound_us']:.0f}); "
        f"{s['clean_runs']}/{s['runs']} runs with 0 late packets and = virtual time; "
        f"written to {args.out}"
    )


def say_run(what: str, run: dict) -> None:
    """One line on stderr for a live run (the other real-time benchmarks call it too)."""
    loops = " ".join(
        f"{role} {100 * share:.0f}%" for role, share in run["loop_cpu_share"].items() if share
    )
    print(
        f"{what}: node p99 {run['node_lateness_p99_us']:.0f} µs, late {run['packets_late']}, "
        f"misses {run['deadline_misses']}, = virtual {run['equals_virtual_time']}, "
        f"load {run['load_average_1min_at_start']:.1f}, loops {loops or 'n/a'}",
        file=sys.stderr,
        flush=True,
    )


if __name__ == "__main__":
    main()
