"""In-process speed: simulated seconds per wall second, beside a naive loop in the same run.

    python bench/sim_speed.py [--repeat 5] [--t-end 10] [--substeps 1] [--out ...json]

For each paper scenario (scenarios/paper_*.toml, PHANToM Omni, dt = 1 ms,
RK4) and lossy_fig8, and each physics substep count, times
``wavebed.inprocess.simulate`` (the whole call: model, links, loop and the
signals, not just the loop) and its naive peer (bench/naive_loop.py: the
obvious Pinocchio loop, semi-implicit Euler with 4 substeps, ring-buffer
delays, the Cor. 1 controller; on the scenario itself when it is position
feedback, else on paper_fig9), alternating the two ``--repeat`` times and
keeping the fastest of each (the least disturbed by other load). ``simulate``
runs its default engine (the compiled loop, wavebed/native, where it runs the
scenario) and, alternated with it, the Python loop (``engine="python"``): the
same compiled ticks and the same bits, reported as the compiled/Python speed ratio. Reports the
real-time factor beside the issue's target (>= 50x), the speed relative to
the naive loop (target >= 1.75x), the ratio of each substep count to 1, CPU
time beside wall time, and the load average at the start and the end
(docs/decisions/0013-one-implementation-in-numba.md).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# this checkout's packages, and the naive peer beside this script (as bench/run.py does)
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from naive_loop import naive_run  # noqa: E402

from wavebed.core.scenario_load import load_scenario  # noqa: E402
from wavebed.inprocess import simulate  # noqa: E402

SCENARIOS = (*sorted(p.stem for p in (ROOT / "scenarios").glob("paper_*.toml")), "lossy_fig8")
TARGET_REAL_TIME_FACTOR = 50.0
TARGET_RATIO_TO_NAIVE = 1.75
NAIVE_DEFAULT = "paper_fig9"  # the naive loop is position feedback (Cor. 1)
MIN_T_END = {"lossy_fig8": 5.0}  # its blackout is at 4-4.5 s


def timed(run) -> tuple[float, float]:
    """(wall s, CPU s) of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    run()
    return time.perf_counter() - wall, time.process_time() - cpu


def measure(name: str, substeps: int, t_end: float, repeat: int) -> dict:
    """The fastest of ``repeat`` alternated runs of ours and of the naive peer."""
    t_end = max(t_end, MIN_T_END.get(name, 0.0))
    scenario = load_scenario(
        ROOT / "scenarios" / f"{name}.toml", [f"t_end={t_end}", f"robot.substeps={substeps}"]
    )
    peer_name = name if scenario.architecture == "position_feedback" else NAIVE_DEFAULT
    peer = load_scenario(ROOT / "scenarios" / f"{peer_name}.toml", [f"t_end={t_end}"])
    ours, python, naive, runs = [], [], [], []
    for _ in range(repeat):
        ours.append(timed(lambda: runs.append(simulate(scenario))))
        python.append(timed(lambda: simulate(scenario, engine="python")))
        naive.append(timed(lambda: naive_run(peer)))
    wall, cpu = min(ours)
    python_wall = min(python)[0]
    naive_wall, naive_cpu = min(naive)
    # a run that diverged stopped early: its speed is over the ticks it ran
    ticks = runs[0].steps
    simulated = ticks * scenario.dt
    return {
        "scenario": name,
        "substeps": substeps,
        "t_end": t_end,
        "ticks": ticks,
        "ended_by": str(runs[0].ended_by),
        "engine": runs[0].engine,
        "wall_s": wall,
        "cpu_s": cpu,
        "loop_wall_s": min(r.wall_time_s for r in runs),
        "ticks_per_s": ticks / wall,
        "real_time_factor": simulated / wall,
        "python_engine_real_time_factor": simulated / python_wall,
        "ratio_to_python_engine": python_wall / wall,
        "naive_scenario": peer_name,
        "naive_wall_s": naive_wall,
        "naive_cpu_s": naive_cpu,
        "naive_real_time_factor": t_end / naive_wall,
        "ratio_to_naive": (simulated / wall) / (t_end / naive_wall),
        "cpu_ratio_to_naive": (simulated / cpu) / (t_end / naive_cpu),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--substeps", default="1", help="comma-separated list, e.g. 1,2,4")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/sim_speed.json")
    args = parser.parse_args()
    load_before = os.getloadavg()
    rows = []
    for name in args.scenarios.split(","):
        for sub in args.substeps.split(","):
            rows.append(measure(name, int(sub), args.t_end, args.repeat))
            print(f"  {name} substeps {sub}: {rows[-1]['real_time_factor']:.1f}x", flush=True)
    default = {r["scenario"]: r["wall_s"] for r in rows if r["substeps"] == 1}
    for r in rows:
        base = default.get(r["scenario"])
        r["wall_ratio_to_substeps_1"] = r["wall_s"] / base if base else None
    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "load_average": {"start": load_before, "end": os.getloadavg()},
        "target_real_time_factor": TARGET_REAL_TIME_FACTOR,
        "target_ratio_to_naive": TARGET_RATIO_TO_NAIVE,
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(
        f"{'scenario':18} {'sub':>3} {'x real time':>11} {'python':>7} {'naive':>7} "
        f"{'ours/naive':>10} {'(cpu)':>6}   targets >= {TARGET_REAL_TIME_FACTOR:g}x, "
        f">= {TARGET_RATIO_TO_NAIVE}x"
    )
    for r in rows:
        print(
            f"{r['scenario']:18} {r['substeps']:3d} {r['real_time_factor']:11.1f} "
            f"{r['python_engine_real_time_factor']:7.1f} "
            f"{r['naive_real_time_factor']:7.1f} {r['ratio_to_naive']:10.2f} "
            f"{r['cpu_ratio_to_naive']:6.2f}"
            + ("" if r["engine"] == "compiled" else f"  [{r['engine']}]")
            + ("" if r["ended_by"] == "finished" else f"  ({r['ended_by']} at tick {r['ticks']})")
        )
    start, end = result["load_average"]["start"], result["load_average"]["end"]
    print(f"load average (1, 5, 15 min): start {start}, end {end}")
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
