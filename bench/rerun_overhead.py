"""What Rerun logging costs: in-process wall time on vs off, per-tick cost of a
side's live log, and real-time 1 kHz timing with live logging (`--rerun
connect` to a local `rerun --serve-grpc`, and `--rerun save`) against none.

    python bench/rerun_overhead.py [--scenario paper_fig9] [--repeats 5] [--rt-t-end 60]
        [--rt-repeats 1] [--rt-sinks off,connect,save]

1. In-process (target ratio <= 1.15): `simulate` + `write_run` with and
   without `log_sim` (save to .rrd) in one process, rerun-sdk imported once
   up front (like a sweep); median of ``--repeats``. The one-time
   `import rerun` and the end-to-end `wavebed sim` CLI ratio are reported too.
   The .rrd size, and with `--rerun-every 10`.
2. A side node's live log in real time: what the loop itself spends
   (`SideRecorder.poll`: a window handed to the logger process every 100
   ticks), µs per tick on average and the longest single poll, for the robot
   and the controller, over the rows of a real run.
3. Real time, in the same run: `wavebed run --mode realtime` alternating
   `--rerun off`, `--rerun connect=…` (a `rerun --serve-grpc` started here,
   headless, the viewer next to sys.executable, at nice 19 like the nodes'
   loggers) and `--rerun save`: per side, ticks within 0.5 ms, lateness
   p50/p99/max, deadline misses, late packets. ``live``: p99 lateness with
   live logging / without (worst side, target <= 1.15) and the late packets
   it caused (target 0); the recording's bytes per second of run (save).

Writes bench/results/rerun_overhead.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

from wavebed.analysis.results import write_run
from wavebed.core.scenario_load import load_scenario
from wavebed.inprocess import simulate

ROOT = Path(__file__).resolve().parent.parent

TARGET_RATIO = 1.15
GRPC_PORT = 9931  # the bench's own gRPC server (not a viewer's 9876)


def in_process(scenario_path: Path, repeats: int, tmp: Path) -> dict:
    import rerun  # noqa: F401  (the one-time import, outside the timed region)

    from wavebed.recording import log_sim

    scenario = load_scenario(scenario_path)
    times: dict[str, list[float]] = {"off": [], "save": []}
    size = size_10 = 0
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
            if mode == "save" and i == 0:
                log_sim(f"save={out / 'every10.rrd'}", "bench-10", raw.resolved, out, every=10)
                size_10 = (out / "every10.rrd").stat().st_size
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
        "rrd_bytes_per_s": size / scenario.t_end,
        "rrd_bytes_every_10": size_10,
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
    """Feed a real run's rows, tick by tick, to a real-time SideRecorder (its logger saves)."""
    from wavebed.core.signals import SignalLog
    from wavebed.recording.live import LivePipe
    from wavebed.recording.side_recorder import SideRecorder

    scenario = load_scenario(scenario_path)
    raw = simulate(scenario)
    steps, n = raw.steps, raw.resolved.n
    result = {}
    for role, names in (
        ("robot", ("q", "qdot", "tau_s", "tau_motor", "z1", "v1", "kinetic_energy")),
        ("controller", ("v2", "uc", "yc", "z2", "q_fb" if "q_fb" in raw.signals else "xc")),
    ):
        widths = {name: 0 if name == "kinetic_energy" else n for name in names}
        widths["used_send_tick"] = 0  # as a side node logs it (split/results/parts.py: USED)
        node = SimpleNamespace(
            log=SignalLog(steps, widths),
            stats=SimpleNamespace(received=0, late=0, rejected={}),
            stop_at=steps,
        )
        path = tmp / f"live-{role}.rrd"
        spec = ("side", role, raw.resolved, f"save={path}", "bench-live", path, 1)
        recorder = SideRecorder(LivePipe(spec, realtime=True), role)
        longest, total = 0.0, 0.0
        rows = [(*(raw.signals[n][k] for n in names), max(k - 150, -1)) for k in range(steps)]
        for k in range(steps):
            node.log.write(k, *rows[k])
            start = time.perf_counter()
            recorder.poll(node)
            spent = time.perf_counter() - start
            total, longest = total + spent, max(longest, spent)
        report = recorder.close(node)
        result[role] = {
            "us_per_tick": total / steps * 1e6,
            "longest_poll_us": longest * 1e6,
            "dropped_windows": report.dropped,
        }
    return result


def grpc_server(port: int) -> subprocess.Popen:
    """A headless `rerun --serve-grpc` (the viewer of this interpreter) at nice 19."""
    from wavebed.recording.sinks import listening, viewer_path

    viewer = viewer_path()
    if viewer is None:
        raise SystemExit("rerun_overhead: no `rerun` next to the interpreter nor in PATH")
    cmd = ["nice", "-n", "19", viewer, "--serve-grpc", "--port", str(port)]
    server = subprocess.Popen(
        [*cmd, "--server-memory-limit", "25%"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={k: v for k, v in os.environ.items() if k != "DISPLAY"},
        start_new_session=True,  # the venv's `rerun` is a wrapper: stop its group
    )
    if not listening(f"rerun+http://127.0.0.1:{port}/proxy", 20.0):
        os.killpg(server.pid, signal.SIGKILL)
        raise SystemExit(f"rerun_overhead: `rerun --serve-grpc` did not listen on {port}")
    return server


def realtime(scenario_path: Path, t_end: float, repeats: int, sinks: list[str], tmp: Path) -> dict:
    """Alternating runs per sink (so a busy machine hurts each alike); the last of each."""
    out: dict = {"runs": []}
    url = f"rerun+http://127.0.0.1:{GRPC_PORT}/proxy"
    server = grpc_server(GRPC_PORT) if "connect" in sinks else None
    try:
        for i in range(repeats):
            for sink in sinks:
                target = tmp / f"rt-{sink}-{i}"
                cmd = [sys.executable, "-m", "wavebed.cli", "run", str(scenario_path), "--quiet"]
                cmd += ["--mode", "realtime", f"--set=t_end={t_end}", "--out", str(target)]
                arg = f"connect={url}" if sink == "connect" else sink
                done = subprocess.run(
                    [*cmd, "--rerun", arg], cwd=ROOT, capture_output=True, text=True
                )
                if done.returncode != 0:
                    raise SystemExit(f"rerun_overhead: {sink} run failed: {done.stderr[-2000:]}")
                split = json.loads((target / "summary.json").read_text())["split"]
                out[sink] = {
                    role: {**split[role]["timing"], "packets_late": split[role]["packets_late"]}
                    for role in ("robot", "controller")
                }
                out[sink]["dropped_lines"] = [
                    line for line in done.stderr.splitlines() if "live Rerun log" in line
                ]
                load = os.getloadavg()[0]  # a shared machine: say how busy it was
                out["runs"].append({"rerun": sink, "load_1min": load, **out[sink]})
                if sink == "save":
                    out["rrd_bytes"] = (target / "run.rrd").stat().st_size
                    out["rrd_bytes_per_s"] = out["rrd_bytes"] / t_end
    finally:
        if server is not None:
            os.killpg(server.pid, signal.SIGTERM)
            server.wait(timeout=10)
    for sink in sinks:
        if sink != "off" and "off" in out:
            out[f"live_{sink}"] = live_figures(out["off"], out[sink])
    return out


def live_figures(off: dict, on: dict) -> dict:
    """p99 lateness with live logging / without (worst side) and the late packets it caused."""
    roles = ("robot", "controller")
    ratios = {r: on[r]["lateness_p99_us"] / max(off[r]["lateness_p99_us"], 1e-9) for r in roles}
    caused = sum(on[r]["packets_late"] for r in roles) - sum(off[r]["packets_late"] for r in roles)
    return {
        "p99_ratio": max(ratios.values()),
        "p99_ratio_per_side": ratios,
        "target_ratio": TARGET_RATIO,
        "late_packets_caused": max(caused, 0),
        "late_packets_target": 0,
    }


def print_in_process(result: dict) -> None:
    ip = result["in_process"]
    print(
        f"in-process {ip['scenario']} ({ip['ticks']} ticks): off {ip['off_s']:.3f} s, "
        f"save {ip['save_s']:.3f} s, ratio {ip['ratio']:.3f} (target <= {TARGET_RATIO}); "
        f"{ip['logging_us_per_tick']:.1f} µs/tick; rrd {ip['rrd_bytes'] / 1e6:.1f} MB "
        f"({ip['rrd_bytes_every_10'] / 1e6:.1f} MB with --rerun-every 10)"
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_fig9")
    parser.add_argument(
        "--repeats", type=int, default=5, help="in-process repeats (0: the real-time part only)"
    )
    parser.add_argument("--rt-t-end", type=float, default=60.0, help="0 skips the real-time part")
    parser.add_argument("--rt-repeats", type=int, default=1)
    parser.add_argument(
        "--rt-sinks",
        default="off,connect,save",
        help="real-time runs, alternating (connect: a local rerun --serve-grpc)",
    )
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/rerun_overhead.json")
    args = parser.parse_args()
    scenario = ROOT / "scenarios" / f"{args.scenario}.toml"
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        machine = {"platform": platform.platform(), "python": platform.python_version()}
        result: dict = {"machine": machine}
        if args.repeats > 0:
            result["in_process"] = in_process(scenario, args.repeats, tmp)
            result["import_rerun_s"] = import_cost()
            result["cli_end_to_end"] = cli_ratio(scenario, tmp)
            result["live_side_log"] = live_side_cost(scenario, tmp)
        if args.rt_t_end > 0:
            result["realtime"] = {
                "t_end": args.rt_t_end,
                **realtime(scenario, args.rt_t_end, args.rt_repeats, args.rt_sinks.split(","), tmp),
            }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    if "in_process" in result:
        print_in_process(result)
    for run in result["realtime"]["runs"] if "realtime" in result else ():
        sink = run["rerun"]
        for role, t in ((r, run[r]) for r in ("robot", "controller")):
            print(
                f"realtime --rerun {sink:4} {role:10} (load {run['load_1min']:.1f}) within 0.5 ms "
                f"{100 * t['within_0.5ms_fraction']:.2f} % | p50 {t['lateness_p50_us']:.0f} "
                f"p99 {t['lateness_p99_us']:.0f} max {t['lateness_max_us']:.0f} µs | "
                f"misses {t['deadline_misses']} | late packets {t['packets_late']}"
            )
    rt = result.get("realtime", {})
    for sink in ("connect", "save"):
        if f"live_{sink}" in rt:
            live = rt[f"live_{sink}"]
            print(
                f"live logging ({sink}) / none, same run: p99 lateness ratio "
                f"{live['p99_ratio']:.2f} (target <= {TARGET_RATIO}); late packets caused "
                f"{live['late_packets_caused']} (target 0)"
            )
    if "rrd_bytes_per_s" in rt:
        print(f"real-time recording: {rt['rrd_bytes_per_s'] / 1e6:.2f} MB per s of run")
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
