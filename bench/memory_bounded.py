"""Peak memory of a long run against a short one, in process and split, in the same run.

    python bench/memory_bounded.py [--long 3600] [--short 20] [--scenario paper_fig9]
                                   [--commands sim,run]
                                   [--out bench/results/memory_bounded.json]

Runs ``wavebed sim <scenario> t_end=<s>`` (in process) and ``wavebed run``
(split, virtual time: netem, robot and controller as processes, then the
merge) as a child process for the short and the long t_end, with the figure
(the whole command: the run, the analysis, signals.npz, figure.png,
summary.json) and reads the child's peak resident set size (``ru_maxrss``
from ``os.wait4``, KiB on Linux: the child's, or the largest of the
processes it waited for: for ``run`` the largest of the launcher, its
three nodes and the merge). Reports both peaks and their ratio beside the
target (long ≤ 1.2 × short), the wall time of each
run and the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET_RATIO = 1.2


def peak_rss_of_run(scenario: str, t_end: float, out: Path, command: str = "sim") -> dict:
    """Run ``wavebed <command>`` in a child; its peak RSS (MiB), wall time and files."""
    args = [sys.executable, "-m", "wavebed", command, str(ROOT / "scenarios" / f"{scenario}.toml")]
    args += ["--set", f"t_end={t_end}", "--out", str(out), "--quiet", "--rerun", "off"]
    start = time.perf_counter()
    with tempfile.TemporaryFile() as errors:
        child = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=errors)
        _, status, usage = os.wait4(child.pid, 0)  # this child's own rusage
        child.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - start
        if child.returncode != 0:
            errors.seek(0)
            raise SystemExit(f"t_end={t_end}: {errors.read().decode().strip()}")
    peak = usage.ru_maxrss  # KiB on Linux
    npz = out / "signals.npz"
    return {
        "t_end_s": t_end,
        "peak_rss_mib": peak / 1024,
        "wall_s": wall,
        "signals_npz_mib": npz.stat().st_size / 2**20,
        "load_at_start": os.getloadavg(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_fig9")
    parser.add_argument("--short", type=float, default=20.0, help="t_end of the short run, s")
    parser.add_argument("--long", type=float, default=3600.0, help="t_end of the long run, s")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/memory_bounded.json")
    parser.add_argument("--commands", default="sim,run", help="sim, run or both")
    args = parser.parse_args()
    result: dict = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "scenario": args.scenario,
        "target_ratio": TARGET_RATIO,
    }
    for command in args.commands.split(","):
        with tempfile.TemporaryDirectory() as tmp:
            short = peak_rss_of_run(args.scenario, args.short, Path(tmp) / "short", command)
            print(f"{command} t_end={args.short:g} s: peak RSS {short['peak_rss_mib']:.1f} MiB")
            long = peak_rss_of_run(args.scenario, args.long, Path(tmp) / "long", command)
        ratio = long["peak_rss_mib"] / short["peak_rss_mib"]
        print(f"{command} t_end={args.long:g} s: peak RSS {long['peak_rss_mib']:.1f} MiB")
        print(f"{command} ratio {ratio:.3f} (target <= {TARGET_RATIO})  load {os.getloadavg()}")
        result[command] = {
            "short": short,
            "long": long,
            "ratio_long_to_short": ratio,
            "meets_target": ratio <= TARGET_RATIO,
        }
    result["load_at_end"] = os.getloadavg()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
