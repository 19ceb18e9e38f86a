"""In-process speed: simulated seconds per wall second on the paper scenarios.

    python bench/sim_speed.py [--repeat 3] [--t-end 10] [--out bench/results/sim_speed.json]

For each paper scenario (PHANToM Omni, dt = 1 ms) and each physics substep
count, runs `wavebed.inprocess.simulate` `--repeat` times and keeps the fastest
(the least disturbed by other load on a shared machine). Reports ticks per
second and the real-time factor beside the issue's target (>= 50x), and the
ratio of each substep count to the default (1), measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

from wavebed.core.scenario_load import load_scenario
from wavebed.inprocess import simulate

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ("paper_fig6", "paper_fig7", "paper_fig8", "paper_fig9")
TARGET_REAL_TIME_FACTOR = 50.0


def measure(name: str, substeps: int, t_end: float, repeat: int) -> dict:
    scenario = load_scenario(
        ROOT / "scenarios" / f"{name}.toml", [f"t_end={t_end}", f"robot.substeps={substeps}"]
    )
    best = min(simulate(scenario).wall_time_s for _ in range(repeat))
    return {
        "scenario": name,
        "substeps": substeps,
        "ticks": scenario.steps,
        "wall_s": best,
        "ticks_per_s": scenario.steps / best,
        "real_time_factor": t_end / best,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--substeps", default="1,2,4", help="comma-separated list")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/sim_speed.json")
    args = parser.parse_args()
    rows = [
        measure(name, int(sub), args.t_end, args.repeat)
        for name in SCENARIOS
        for sub in args.substeps.split(",")
    ]
    default = {r["scenario"]: r["wall_s"] for r in rows if r["substeps"] == 1}
    for r in rows:
        r["wall_ratio_to_substeps_1"] = r["wall_s"] / default[r["scenario"]] if default else None
    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "target_real_time_factor": TARGET_REAL_TIME_FACTOR,
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"{'scenario':12} {'substeps':>8} {'ticks/s':>10} {'x real time':>12} (target >= 50x)")
    for r in rows:
        print(
            f"{r['scenario']:12} {r['substeps']:8d} {r['ticks_per_s']:10.0f} "
            f"{r['real_time_factor']:12.1f}"
        )
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
