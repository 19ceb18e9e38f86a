"""Live runs over UDP beside live runs over Zenoh, in the same benchmark run.

    python bench/transport_realtime.py [--runs 5] [--t-end 20] [--scenario paper_fig9]
                                       [--out FILE]

``wavebed sim`` once (the virtual-time reference), then ``--runs`` pairs of
``wavebed run SCENARIO --mode realtime`` with the default options, one with
``--transport zenoh`` and one with ``--transport udp``, alternating so both
see the same machine. Each run is measured as bench/realtime_vs_rtcheck.py
measures it (its ``live_run``: the worse side's tick lateness p99, late
packets, bit identity with virtual time, the load average at its start).
Reports per transport the median and worst node p99, the late packets of
all runs, the runs with 0 late packets and equal to virtual time, and the
runs that failed (kept with their error: on a loaded machine a node can start
later than its peers' --peer-timeout).
Writes bench/results/transport_realtime.json.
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

from realtime_vs_rtcheck import ROOT, live_run, signals, wavebed

TRANSPORTS = ("zenoh", "udp")


def summarise(all_runs: list[dict]) -> dict:
    runs = [r for r in all_runs if not r.get("failed")]
    p99 = [r["node_lateness_p99_us"] for r in runs] or [float("nan")]
    return {
        "runs": len(all_runs),
        "failed_runs": len(all_runs) - len(runs),
        "median_node_p99_us": median(p99),
        "worst_node_p99_us": max(p99),
        "packets_late_all_runs": sum(r["packets_late"] for r in runs),
        "clean_runs": sum(r["packets_late"] == 0 and r["equals_virtual_time"] for r in runs),
        "worst_within_0.5ms_fraction": min((r["within_0.5ms_fraction"] for r in runs), default=0),
    }


def one_run(scenario: Path, t_end: float, out: Path, reference: dict, transport: str) -> dict:
    """live_run over ``transport``; a run that fails is kept, with its error, not hidden."""
    load = os.getloadavg()[0]
    try:
        return live_run(scenario, t_end, out, reference, ["--transport", transport])
    except subprocess.CalledProcessError as err:
        tail = (err.stderr or "").strip().splitlines()[-3:]
        return {"failed": True, "load_average_1min_at_start": load, "error": tail}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="live runs per transport")
    parser.add_argument("--t-end", type=float, default=20.0, help="s per live run")
    parser.add_argument("--scenario", default="paper_fig9")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/transport_realtime.json")
    args = parser.parse_args()
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    scenario = ROOT / "scenarios" / f"{args.scenario}.toml"
    runs: dict[str, list[dict]] = {t: [] for t in TRANSPORTS}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        virtual = work / "virtual"
        sim_args = ["--quiet", "--no-figure", f"--set=t_end={args.t_end}", "--out", str(virtual)]
        wavebed("sim", str(scenario), *sim_args)
        reference = signals(virtual)
        for i in range(args.runs):
            for transport in TRANSPORTS:
                out = work / f"{transport}{i}"
                run = one_run(scenario, args.t_end, out, reference, transport)
                runs[transport].append(run)
                if run.get("failed"):
                    print(f"{transport} run {i + 1}: failed: {run['error']}", file=sys.stderr)
                    continue
                print(
                    f"{transport} run {i + 1}/{args.runs}: node p99 "
                    f"{run['node_lateness_p99_us']:.0f} µs, late {run['packets_late']}, "
                    f"= virtual {run['equals_virtual_time']}, "
                    f"load {run['load_average_1min_at_start']:.1f}",
                    file=sys.stderr,
                    flush=True,
                )
    summary = {t: summarise(r) for t, r in runs.items()}
    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "scenario": args.scenario,
        "t_end": args.t_end,
        "summary": summary,
        "udp_over_zenoh_median_p99": summary["udp"]["median_node_p99_us"]
        / summary["zenoh"]["median_node_p99_us"],
        "runs": runs,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"{'':26}{'zenoh':>10}{'udp':>10}")
    for label, key in (
        ("median node p99 (µs)", "median_node_p99_us"),
        ("worst node p99 (µs)", "worst_node_p99_us"),
        ("late packets (all runs)", "packets_late_all_runs"),
        ("clean runs", "clean_runs"),
        ("failed runs", "failed_runs"),
    ):
        print(f"{label:26}" + "".join(f"{summary[t][key]:10.1f}" for t in TRANSPORTS))
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
