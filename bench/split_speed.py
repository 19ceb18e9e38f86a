"""Split-process speed: `wavebed run` (three processes over Zenoh, virtual time)
against `wavebed sim` (one process) on the same scenario, as a ratio.

    python bench/split_speed.py [--t-end 10] [--scenarios paper_fig6,paper_fig9]

Writes bench/results/split_speed.json. Target (issue 3): split virtual time
>= 10x real time for a 10 s paper scenario on a 2-core machine. The split
figure is the sides' own loop time (join and merge excluded) and, beside it,
the whole command's wall time.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET_REAL_TIME_FACTOR = 10.0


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--scenarios", default="paper_fig6,paper_fig8,paper_fig9")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/split_speed.json")
    args = parser.parse_args()
    rows = [measure(name, args.t_end) for name in args.scenarios.split(",")]
    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "target_split_real_time_factor": TARGET_REAL_TIME_FACTOR,
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(
        f"{'scenario':12} {'in-process':>11} {'split':>7} {'ratio':>6}"
        "  (x real time; target split >= 10)"
    )
    for r in rows:
        print(
            f"{r['scenario']:12} {r['in_process_real_time_factor']:11.1f} "
            f"{r['split_real_time_factor']:7.1f} {r['in_process_over_split_ratio']:6.1f}"
        )
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
