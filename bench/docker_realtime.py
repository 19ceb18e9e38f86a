"""Docker real time against the host, in the same run.

    python bench/docker_realtime.py [--runs 3] [--t-end 10] [--scenario paper_fig9]
                                    [--image wavebed:latest] [--no-collector] [--out FILE]

Each round runs, back to back on the same machine (so under the same load):

1. ``docker/run.sh`` with ``RERUN=off`` (three containers, mutual TLS, the
   bridge networks, no Rerun collector);
2. ``wavebed run SCENARIO --mode realtime`` on the host with the options the
   compose nodes ran with (their ``--spin``, read from their report: compose
   passes ``--spin 0``, docs/decisions/0006-realtime-budgets.md);
3. the same on the host with the default options (``host``);
4. ``docker/run.sh`` as shipped (the Rerun collector on), unless ``--no-collector``;

and compares each with ``wavebed sim`` bit for bit (q, qdot, tau_s). The
image must exist (``docker/build.sh``); the secrets are made afresh in a
temporary folder. Target: each Docker figure within 1.5x of the host's with
the same options (median node p99 tick lateness over the rounds) and 0 late
packets at the default margin; the ratio to the default host and the
deadline misses (ticks begun after the next was due, both sides) are reported
beside. Every run records the load average at its start and what scheduling
the nodes got (SCHED_FIFO, or the nodes' "not permitted" reasons).
Writes bench/results/docker_realtime.json.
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from realtime_vs_rtcheck import ROOT, live_run, ratio, read_run, say_run, signals, wavebed

TARGETS = {"docker_over_host_p99": 1.5, "packets_late": 0}
NODES = ("robot", "controller", "netem")
SAME = "host_with_docker_options"  # the host run with the compose nodes' options
HELD_BACK_US = 500.0  # a run whose node p99 exceeds this had a loop held back (its budget)


def docker_run(args, work: Path, label: str, reference: dict, rerun: bool) -> dict:
    """One docker/run.sh: the same figures as a host run, plus what the nodes were granted."""
    results = work / label
    env = {
        **os.environ,
        "SCENARIO": args.scenario,
        "RESULTS_DIR": str(results),
        "SECRETS_DIR": str(work / "secrets"),
        "WAVEBED_IMAGE": args.image,
        "COMPOSE_PROJECT_NAME": f"wbbench{os.getpid()}",
        "WAVEBED_ARGS": f"--set t_end={args.t_end}",
        "RUN_FOLDER": "run",  # results/<scenario>/run (run.sh's default: <UTC time>-docker)
    }
    if not rerun:
        env["RERUN"] = "off"
    load = os.getloadavg()[0]
    done = subprocess.run(
        [str(ROOT / "docker" / "run.sh")], env=env, capture_output=True, text=True, timeout=900
    )
    if done.returncode != 0:
        said = (done.stdout + done.stderr)[-4000:]
        raise SystemExit(f"docker/run.sh failed ({done.returncode}):\n{said}")
    out = results / args.scenario / "run"
    run = read_run(out, reference, ["RERUN=on" if rerun else "RERUN=off"], load)
    split = json.loads((out / "summary.json").read_text())["split"]
    run["not_permitted"] = {r: split[r]["scheduling"]["not_permitted"] for r in NODES}
    run["spin_us"] = split["robot"]["scheduling"]["spin_us"]
    run["run_sh_said"] = [line for line in done.stderr.splitlines() if line.startswith("run: ")]
    return run


def summarise(rounds: list[dict[str, dict]]) -> dict[str, Any]:
    """Medians over the rounds, and each Docker kind over the host as a ratio (the
    target: over the host with the same options)."""
    summary: dict[str, Any] = {}
    host_p99 = median(r["host"]["node_lateness_p99_us"] for r in rounds)
    same_p99 = median(r[SAME]["node_lateness_p99_us"] for r in rounds)
    same_misses = sum(r[SAME]["deadline_misses"] for r in rounds)
    for kind in rounds[0]:
        runs = [r[kind] for r in rounds]
        p99 = median(r["node_lateness_p99_us"] for r in runs)
        summary[kind] = {
            "median_node_p99_us": p99,
            "worst_node_p99_us": max(r["node_lateness_p99_us"] for r in runs),
            "worst_within_0.5ms_fraction": min(r["within_0.5ms_fraction"] for r in runs),
            "median_deadline_misses": median(r["deadline_misses"] for r in runs),
            "worst_deadline_misses": max(r["deadline_misses"] for r in runs),
            "packets_late_all_runs": sum(r["packets_late"] for r in runs),
            "runs_equal_to_virtual_time": sum(r["equals_virtual_time"] for r in runs),
            "runs_under_fifo": sum(set(r["scheduling"].values()) == {"SCHED_FIFO"} for r in runs),
            "p99_over_host": ratio(p99, host_p99),
            "p99_over_host_same_options": ratio(p99, same_p99),
            # the tail: all rounds' misses over the same-options host's (counted as 1 if 0)
            "misses_over_host_same_options": sum(r["deadline_misses"] for r in runs)
            / max(same_misses, 1),
            "runs_held_back": sum(r["node_lateness_p99_us"] > HELD_BACK_US for r in runs),
            # what each loop needed of a core, against its cgroup's real-time budget
            "median_loop_cpu_share": {
                role: median(r["loop_cpu_share"][role] or 0.0 for r in runs) for role in NODES
            },
            "rt_budget_share": runs[-1]["rt_budget_share"],
        }
        if kind.startswith("docker"):
            over = summary[kind]["p99_over_host_same_options"] or 0
            close = over <= TARGETS["docker_over_host_p99"]
            clean = summary[kind]["packets_late_all_runs"] == TARGETS["packets_late"]
            summary[kind]["meets_targets"] = close and clean
    return summary


def _percent(share: float | None) -> str:
    return "none" if share is None else f"{100 * share:.0f}%"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="rounds (host, Docker, ...)")
    parser.add_argument("--t-end", type=float, default=10.0, help="s per live run")
    parser.add_argument("--scenario", default="paper_fig9")
    parser.add_argument("--image", default=os.environ.get("WAVEBED_IMAGE", "wavebed:latest"))
    parser.add_argument("--no-collector", action="store_true", help="skip the RERUN=on runs")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/docker_realtime.json")
    args = parser.parse_args()
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    if subprocess.run(["docker", "image", "inspect", args.image], capture_output=True).returncode:
        parser.error(f"no image {args.image}: build it with docker/build.sh (or give --image)")
    scenario = ROOT / "scenarios" / f"{args.scenario}.toml"
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        env = {**os.environ, "SECRETS_DIR": str(work / "secrets")}
        subprocess.run([str(ROOT / "docker" / "make-secrets.sh")], env=env, check=True)
        wavebed("sim", str(scenario), "--quiet", "--no-figure", f"--set=t_end={args.t_end}",
                "--out", str(work / "virtual"))  # fmt: skip
        reference = signals(work / "virtual")
        rounds = []
        for i in range(args.runs):
            one = {"docker": docker_run(args, work, f"docker{i}", reference, rerun=False)}
            same = ["--spin", f"{one['docker']['spin_us'] * 1e-6:g}"]  # the compose nodes'
            one[SAME] = live_run(scenario, args.t_end, work / f"same{i}", reference, same)
            one["host"] = live_run(scenario, args.t_end, work / f"host{i}", reference, [])
            if not args.no_collector:
                one["docker_collector"] = docker_run(args, work, f"dockerc{i}", reference, True)
            rounds.append(one)
            for kind, run in one.items():
                say_run(f"round {i + 1}/{args.runs} {kind}", run)
    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "scenario": args.scenario,
        "t_end": args.t_end,
        "image": args.image,
        "targets": TARGETS,
        "rounds": rounds,
        "summary": summarise(rounds),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    for kind, s in result["summary"].items():
        print(
            f"{kind}: median node p99 {s['median_node_p99_us']:.0f} µs "
            f"({s['p99_over_host_same_options']:.2f}x the host with the same options, "
            f"{s['p99_over_host']:.2f}x with its defaults), "
            f"deadline misses median {s['median_deadline_misses']:g}, "
            f"{s['packets_late_all_runs']} late packets, "
            f"{s['runs_under_fifo']}/{args.runs} runs under SCHED_FIFO; loops "
            + ", ".join(
                f"{role} {100 * share:.0f}% of a core (budget {_percent(budget)})"
                for role, share in s["median_loop_cpu_share"].items()
                for budget in [s["rt_budget_share"].get(role)]
            )
        )
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
