"""How far one netem proxy goes (bench/results/proxy_throughput.md): its CPU per forwarded frame, in
virtual time (as fast as it goes) and in real time (one session at 1 kHz), directly and
through `wavebed router`.

    python bench/proxy_throughput.py [--t-end 10] [--scenario paper_fig9] [--quick]

Starts the three nodes (and, for the router cases, `wavebed router`) as child
processes, reaps each with ``os.wait4`` for its own CPU time (user + system),
and reads the frames each proxy direction forwarded from summary.json. Each
case runs twice, for t_end and for 1 s: the differences take out
what does not grow with the run (Python start-up, imports, join, merge).
Figures per case (``marginal``: from the differences):

- ``proxy_cpu_us_per_frame``: proxy CPU time / frames forwarded (both
  directions); ``proxy_frames_per_cpu_s`` its inverse: the frames one core
  of proxy could forward, the proxy's throughput ceiling;
- ``proxy_frames_per_wall_s``: frames forwarded / the proxy's wall time (virtual
  time: what this run reached, bounded by the sides and Zenoh too);
- real time: ``<role>_cpu_load``, CPU time / wall time of each process (1.0 =
  one core), the load one live session puts on the proxy (and router) host;
  ``sessions_per_core``: 1 / proxy load (and 1 / router load with a router).

Writes bench/results/proxy_throughput.json (with the load average before and after).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROLES = ("netem", "robot", "controller")
SHORT_T_END = 1.0  # s: the shorter run of each case (fig9 delays reach 0.42 s)


def _start(args: list[str]) -> tuple[subprocess.Popen, float]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "wavebed.cli", *args],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    return proc, time.perf_counter()


def _reap(proc: subprocess.Popen, began: float) -> dict[str, float]:
    """Wait for ``proc``; its exit code, wall time and CPU time (s)."""
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return {
        "code": proc.returncode,
        "wall_s": time.perf_counter() - began,
        "cpu_s": usage.ru_utime + usage.ru_stime,
    }


def _free_endpoint() -> str:
    from wavebed.transport.base import free_port

    return f"tcp/127.0.0.1:{free_port()}"


def measure(scenario: Path, mode: str, t_end: float, via_router: bool) -> dict:
    endpoint = _free_endpoint()
    router = None
    if via_router:
        router = _start(["router", "--listen", endpoint])
        assert router[0].stderr is not None
        router[0].stderr.readline()  # "listening": the router is up
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        common = [str(scenario), "--run", f"bench-{os.getpid()}-{time.time_ns()}", "--out"]
        common += [str(out), "--mode", mode, "--quiet", "--no-figure", f"--set=t_end={t_end}"]
        where = {
            role: ["--router", endpoint]
            if via_router
            else (["--listen", endpoint] if role == "netem" else ["--connect", endpoint])
            for role in ROLES
        }
        nodes = {role: _start([role, *common, *where[role]]) for role in ROLES}
        usage = {role: _reap(*nodes[role]) for role in ROLES}
        if router is not None:
            router[0].send_signal(signal.SIGTERM)
            usage["router"] = _reap(*router)
        failed = {r: u["code"] for r, u in usage.items() if u["code"] != 0}
        if failed:
            errors = {r: nodes[r][0].stderr.read()[-500:] for r in failed if r in nodes}
            raise RuntimeError(f"{scenario.name} {mode}: exit codes {failed} {errors}")
        summary = json.loads((out / "summary.json").read_text())
    directions = summary["split"]["netem"]["directions"].values()
    frames = sum(d["forwarded"] for d in directions)
    proxy = usage["netem"]
    row = {
        "scenario": scenario.stem,
        "mode": mode,
        "via_router": via_router,
        "t_end": t_end,
        "frames_forwarded": frames,
        "proxy_cpu_s": proxy["cpu_s"],
        "proxy_wall_s": proxy["wall_s"],
        "proxy_cpu_us_per_frame": 1e6 * proxy["cpu_s"] / frames,
        "proxy_frames_per_cpu_s": frames / proxy["cpu_s"],
        "proxy_frames_per_wall_s": frames / proxy["wall_s"],
        "processes": usage,
    }
    if mode == "realtime":
        for role, u in usage.items():
            row[f"{role}_cpu_load"] = u["cpu_s"] / u["wall_s"]
        row["sessions_per_core"] = 1 / row["netem_cpu_load"]
        if via_router:
            row["sessions_per_router_core"] = 1 / row["router_cpu_load"]
        late = [summary["split"][s]["packets_late"] for s in ("robot", "controller")]
        row["packets_late"] = sum(late)
    return row


def marginal(long: dict, short: dict) -> dict:
    """What the longer run added over the shorter: per frame and per wall second."""
    frames = long["frames_forwarded"] - short["frames_forwarded"]
    row: dict = {"frames": frames}
    for role in long["processes"]:
        cpu = long["processes"][role]["cpu_s"] - short["processes"][role]["cpu_s"]
        wall = long["processes"][role]["wall_s"] - short["processes"][role]["wall_s"]
        row[f"{role}_cpu_us_per_frame"] = 1e6 * cpu / frames
        if long["mode"] == "realtime":
            row[f"{role}_cpu_load"] = cpu / wall
    row["proxy_frames_per_cpu_s"] = 1e6 / row["netem_cpu_us_per_frame"]
    if long["mode"] == "realtime":
        row["sessions_per_core"] = 1 / row["netem_cpu_load"]
        if "router_cpu_load" in row:
            row["sessions_per_router_core"] = 1 / row["router_cpu_load"]
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--scenario", default="paper_fig9")
    parser.add_argument("--quick", action="store_true", help="2 s runs")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/proxy_throughput.json")
    args = parser.parse_args()
    t_end = 2.0 if args.quick else args.t_end
    if t_end <= SHORT_T_END:
        parser.error(f"--t-end must be above {SHORT_T_END} s")
    scenario = ROOT / "scenarios" / f"{args.scenario}.toml"
    load_before = os.getloadavg()
    rows = []
    for mode in ("virtual", "realtime"):
        for via_router in (False, True):
            row = measure(scenario, mode, t_end, via_router)
            row["marginal"] = marginal(row, measure(scenario, mode, SHORT_T_END, via_router))
            rows.append(row)
    result = {
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_before": load_before,
            "load_after": os.getloadavg(),
        },
        "runs": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    for r in rows:
        m = r["marginal"]
        line = (
            f"{r['mode']:8} router={r['via_router']!s:5} frames={r['frames_forwarded']} "
            f"proxy {m['netem_cpu_us_per_frame']:.1f} us CPU/frame marginal "
            f"({m['proxy_frames_per_cpu_s']:.0f} frames per CPU-s; "
            f"{r['proxy_cpu_us_per_frame']:.1f} us with start-up)"
        )
        if r["mode"] == "realtime":
            line += f", proxy load {m['netem_cpu_load']:.2f} core"
            if r["via_router"]:
                line += f", router load {m['router_cpu_load']:.2f} core"
        print(line)
    print(f"load {load_before} -> {os.getloadavg()}; written {args.out}")


if __name__ == "__main__":
    main()
