"""What Rerun logging costs: in-process wall time on vs off, per-tick cost of a
side's live log, and real-time 1 kHz timing with `--rerun save` on vs off.

    python bench/rerun_overhead.py [--scenario paper_fig9] [--repeats 5] [--rt-t-end 60]

1. In-process (target ratio <= 1.15): `simulate` + `write_run` with and
   without `log_sim` (save to .rrd) in one process, rerun-sdk imported once
   up front (like a sweep); median of ``--repeats``. The one-time
   `import rerun` and the end-to-end `wavebed sim` CLI ratio are reported too.
2. A side node's live log in real time (`SideRecorder`, realtime=True): µs
   of logging per tick on average and the longest single poll (what one tick
   can lose), for the robot and the controller, over the rows of a real run.
3. Real time: `wavebed run --mode realtime` with `--rerun off` and with
   `--rerun save`: per side, ticks within 0.5 ms, lateness p50/p99/max,
   deadline misses, late packets (the figures of bench/realtime_timing.py).

Writes bench/results/rerun_overhead.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from wavebed.analysis.results import write_run
from wavebed.core.scenario_load import load_scenario
from wavebed.inprocess import simulate

ROOT = Path(__file__).resolve().parent.parent

TARGET_RATIO = 1.15


def in_process(scenario_path: Path, repeats: int, tmp: Path) -> dict:
    import rerun  # noqa: F401  (the one-time import, outside the timed region)

    from wavebed.recording import log_sim

    scenario = load_scenario(scenario_path)
    times: dict[str, list[float]] = {"off": [], "save": []}
    size = 0
    for i in range(repeats):
        for mode in ("off", "save"):
            out = tmp / f"inproc-{mode}-{i}"
            start = time.perf_counter()
            raw = simulate(scenario)
            write_run(out, raw, figure=False)
            if mode == "save":
                log_sim("save", f"bench-{i}", raw.resolved, out)
                size = (out / "run.rrd").stat().st_size
            times[mode].append(time.perf_counter() - start)
    off, on = statistics.median(times["off"]), statistics.median(times["save"])
    return {
        "scenario": scenario.name,
        "ticks": scenario.steps,
        "off_s": off,
        "save_s": on,
        "ratio": on / off,
        "target_ratio": TARGET_RATIO,
        "logging_us_per_tick": (on - off) / scenario.steps * 1e6,
        "rrd_bytes": size,
        "all_s": times,
    }


def import_cost() -> float:
    code = "import time, numpy, pinocchio\nt = time.perf_counter()\nimport rerun\n"
    code += "print(time.perf_counter() - t)"
    runs = [float(subprocess.check_output([sys.executable, "-c", code])) for _ in range(3)]
    return statistics.median(runs)


def cli_ratio(scenario_path: Path, tmp: Path) -> dict:
    def once(extra: list[str]) -> float:
        start = time.perf_counter()
        cmd = [sys.executable, "-m", "wavebed.cli", "sim", str(scenario_path), "--quiet"]
        subprocess.run([*cmd, "--no-figure", "--out", str(tmp / "cli"), *extra], check=True)
        return time.perf_counter() - start

    off = statistics.median(once([]) for _ in range(3))
    on = statistics.median(once(["--rerun", "save"]) for _ in range(3))
    return {"off_s": off, "save_s": on, "ratio": on / off}


def live_side_cost(scenario_path: Path, tmp: Path) -> dict:
    """Feed a real run's rows, tick by tick, to a real-time SideRecorder."""
    import rerun as rr

    from robot_side.robots import load_model
    from wavebed.core.signals import SignalLog
    from wavebed.recording.side_recorder import SideRecorder
    from wavebed.recording.sinks import close, open_stream

    scenario = load_scenario(scenario_path)
    raw = simulate(scenario)
    model, steps, n = load_model(scenario.robot.urdf), raw.steps, raw.resolved.n
    result = {}
    for role, names in (
        ("robot", ("q", "qdot", "tau_s", "tau_motor", "z1", "v1", "kinetic_energy")),
        ("controller", ("v2", "uc", "yc", "z2", "q_fb" if "q_fb" in raw.signals else "xc")),
    ):
        widths = {name: 0 if name == "kinetic_energy" else n for name in names}
        node = SimpleNamespace(
            log=SignalLog(steps, widths),
            used=np.maximum(np.arange(steps) - 150, -1),
            stats=SimpleNamespace(received=0, late=0, rejected={}),
            stop_at=steps,
            lateness=np.zeros(steps),  # every tick on time
        )
        rec = open_stream(f"save={tmp / f'live-{role}.rrd'}", "bench-live", tmp / "x.rrd")
        assert isinstance(rec, rr.RecordingStream)
        recorder = SideRecorder(rec, role, raw.resolved, model, realtime=True)
        longest, total = 0.0, 0.0
        rows = [tuple(raw.signals[n][k] for n in names) for k in range(steps)]
        for k in range(steps):
            node.log.write(k, *rows[k])
            start = time.perf_counter()
            recorder.poll(node)
            spent = time.perf_counter() - start
            total, longest = total + spent, max(longest, spent)
        recorder.close(node)
        close(rec)
        result[role] = {"us_per_tick": total / steps * 1e6, "longest_poll_us": longest * 1e6}
    return result


def realtime(scenario_path: Path, t_end: float, repeats: int, tmp: Path) -> dict:
    """Alternating off/save runs (so a busy machine hurts both alike); the last of each."""
    out: dict = {"runs": []}
    for i in range(repeats):
        for sink in ("off", "save"):
            target = tmp / f"rt-{sink}-{i}"
            cmd = [sys.executable, "-m", "wavebed.cli", "run", str(scenario_path), "--quiet"]
            cmd += ["--mode", "realtime", f"--set=t_end={t_end}", "--out", str(target)]
            subprocess.run([*cmd, "--rerun", sink], cwd=ROOT, check=True, capture_output=True)
            split = json.loads((target / "summary.json").read_text())["split"]
            out[sink] = {
                role: {**split[role]["timing"], "packets_late": split[role]["packets_late"]}
                for role in ("robot", "controller")
            }
            load = os.getloadavg()[0]  # a shared machine: say how busy it was
            out["runs"].append({"rerun": sink, "load_1min": load, **out[sink]})
            if sink == "save":
                out["rrd_bytes"] = (target / "run.rrd").stat().st_size
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_fig9")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rt-t-end", type=float, default=60.0, help="0 skips the real-time part")
    parser.add_argument("--rt-repeats", type=int, default=1)
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/rerun_overhead.json")
    args = parser.parse_args()
    scenario = ROOT / "scenarios" / f"{args.scenario}.toml"
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        result = {
            "machine": {"platform": platform.platform(), "python": platform.python_version()},
            "in_process": in_process(scenario, args.repeats, tmp),
            "import_rerun_s": import_cost(),
            "cli_end_to_end": cli_ratio(scenario, tmp),
            "live_side_log": live_side_cost(scenario, tmp),
        }
        if args.rt_t_end > 0:
            result["realtime"] = {
                "t_end": args.rt_t_end,
                **realtime(scenario, args.rt_t_end, args.rt_repeats, tmp),
            }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    ip = result["in_process"]
    print(
        f"in-process {ip['scenario']} ({ip['ticks']} ticks): off {ip['off_s']:.3f} s, "
        f"save {ip['save_s']:.3f} s, ratio {ip['ratio']:.3f} (target <= {TARGET_RATIO}); "
        f"{ip['logging_us_per_tick']:.1f} µs/tick; rrd {ip['rrd_bytes'] / 1e6:.1f} MB"
    )
    cli = result["cli_end_to_end"]
    print(
        f"import rerun {result['import_rerun_s']:.2f} s (once per process); CLI end to end "
        f"off {cli['off_s']:.2f} s, save {cli['save_s']:.2f} s, ratio {cli['ratio']:.2f}"
    )
    for role, c in result["live_side_log"].items():
        print(
            f"live log {role:10}: {c['us_per_tick']:.1f} µs/tick, "
            f"longest poll {c['longest_poll_us']:.0f} µs"
        )
    for run in result["realtime"]["runs"] if "realtime" in result else ():
        sink = run["rerun"]
        for role, t in ((r, run[r]) for r in ("robot", "controller")):
            print(
                f"realtime --rerun {sink:4} {role:10} (load {run['load_1min']:.1f}) within 0.5 ms "
                f"{100 * t['within_0.5ms_fraction']:.2f} % | p50 {t['lateness_p50_us']:.0f} "
                f"p99 {t['lateness_p99_us']:.0f} max {t['lateness_max_us']:.0f} µs | "
                f"misses {t['deadline_misses']} | late packets {t['packets_late']}"
            )
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
