"""Real-time timing at 1 kHz: `wavebed run --mode realtime` for 60 s.

    python bench/realtime_timing.py [--t-end 60] [--scenario paper_fig9] [--margin S]
                                    [--keep DIR]

Reports, per side, the fraction of ticks started within 0.5 ms of their
deadline (target >= 99.9 %), tick lateness p50/p99/max (target p99 <= 200 µs),
deadline misses, and late packets at the playout margin (target 0; the
default margin rule of wavebed.split.realtime.margin unless ``--margin``), and
whether the trajectory equals the virtual-time one bit for bit. Writes
bench/results/realtime_timing.json; ``--keep DIR`` keeps the real-time run's
result files (bench/delay_accuracy.py reads its delays).
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TARGETS = {"within_0.5ms_fraction": 0.999, "lateness_p99_us": 200.0, "packets_late": 0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=60.0)
    parser.add_argument("--scenario", default="paper_fig9")
    parser.add_argument("--margin", type=float, help="default: the scenario's default margin")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/realtime_timing.json")
    parser.add_argument("--keep", type=Path, help="copy the real-time run's result files here")
    args = parser.parse_args()
    scenario = ROOT / "scenarios" / f"{args.scenario}.toml"
    with tempfile.TemporaryDirectory() as tmp:
        rt, vt = Path(tmp) / "rt", Path(tmp) / "vt"
        base = [sys.executable, "-m", "wavebed.cli"]
        common = [str(scenario), "--quiet", f"--set=t_end={args.t_end}"]
        subprocess.run(
            [
                *base,
                "run",
                *common,
                "--mode",
                "realtime",
                *([] if args.margin is None else ["--margin", str(args.margin)]),
                "--out",
                str(rt),
            ],
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
        subprocess.run(
            [*base, "sim", *common, "--no-figure", "--out", str(vt)], cwd=ROOT, check=True
        )
        if args.keep:
            shutil.copytree(rt, args.keep, dirs_exist_ok=True)
        summary = json.loads((rt / "summary.json").read_text())
        margin = summary["split"]["netem"]["margin_s"]
        same = (
            np.load(rt / "signals.npz")["q"].tobytes() == np.load(vt / "signals.npz")["q"].tobytes()
        )
    sides = {
        role: {
            **summary["split"][role]["timing"],
            "packets_late": summary["split"][role]["packets_late"],
        }
        for role in ("robot", "controller")
    }
    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "scenario": args.scenario,
        "t_end": args.t_end,
        "margin_s": margin,
        "targets": TARGETS,
        "sides": sides,
        "netem": summary["split"]["netem"]["directions"],
        "equals_virtual_time": same,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    for role, t in sides.items():
        print(
            f"{role:10} within 0.5 ms {100 * t['within_0.5ms_fraction']:.2f} % (target 99.9) | "
            f"p50 {t['lateness_p50_us']:.0f} p99 {t['lateness_p99_us']:.0f} "
            f"max {t['lateness_max_us']:.0f} µs "
            f"(p99 target 200) | misses {t['deadline_misses']} | late packets {t['packets_late']}"
        )
    print(f"equals virtual time bit for bit: {same}; written to {args.out}")


if __name__ == "__main__":
    main()
