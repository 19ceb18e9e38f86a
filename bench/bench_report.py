"""The figures of each benchmark's JSON, beside their targets, and the markdown table.

A figure is ``{"figure", "value", "unit", "target", "meets"}``: ``target`` is
text such as ">= 50" (None if the project sets none) and ``meets`` is True,
False or None. A comparison is given as a ratio of two figures measured in
the same run (unit "ratio").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

Figure = dict[str, Any]


def fig(name: str, value: Any, unit: str, target: str | None = None) -> Figure:
    """One figure; ``target`` is "<op> <number>" or "== <value>"."""
    value = clean(value)
    return {
        "figure": name,
        "value": value,
        "unit": unit,
        "target": target,
        "meets": meets(value, target),
    }


def meets(value: Any, target: str | None) -> bool | None:
    if target is None or value is None:
        return None
    op, _, bound = target.partition(" ")
    if op == "==":
        return str(value).lower() == bound.lower()
    limit = float(bound)
    return {">=": value >= limit, "<=": value <= limit, ">": value > limit, "<": value < limit}[op]


def clean(value: Any) -> Any:
    """Plain JSON: non-finite floats as None, recursively."""
    if isinstance(value, dict):
        return {k: clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def sim_speed(r: dict) -> list[Figure]:
    target = f">= {r['target_real_time_factor']:g}"
    out = []
    for row in r["rows"]:
        where = f"{row['scenario']}, substeps {row['substeps']}"
        out.append(
            fig(f"in-process speed, {where}", row["real_time_factor"], "x real time", target)
        )
        if "ratio_to_naive" in row:  # the naive loop (bench/naive_loop.py), same run
            peer = f">= {r.get('target_ratio_to_naive', 1.75):g}"
            name = f"in-process speed / naive loop ({row['naive_scenario']}), {where}"
            out.append(fig(name, row["ratio_to_naive"], "ratio", peer))
        if "ratio_to_python_engine" in row:  # the same bits on the Python loop, same run
            name = f"in-process speed, compiled loop / Python loop, {where}"
            out.append(fig(name, row["ratio_to_python_engine"], "ratio"))
        if row["substeps"] != 1 and row.get("wall_ratio_to_substeps_1") is not None:
            out.append(
                fig(f"wall time / substeps 1, {where}", row["wall_ratio_to_substeps_1"], "ratio")
            )
    return out


def split_speed(r: dict) -> list[Figure]:
    target = f">= {r['target_split_real_time_factor']:g}"
    out = []
    for row in r["rows"]:
        s = row["scenario"]
        out.append(
            fig(f"split virtual time, {s}", row["split_real_time_factor"], "x real time", target)
        )
        out.append(
            fig(f"in-process / split speed, {s}", row["in_process_over_split_ratio"], "ratio")
        )
        out.append(
            fig(
                f"split command end to end, {s}",
                row["split_command_real_time_factor"],
                "x real time",
            )
        )
    startup = r.get("startup")
    for transport in ("zenoh", "udp"):
        if startup is None or transport not in startup:
            continue
        t, where = startup[transport], f"{startup['scenario']}, {transport}"
        target = f"<= {r['target_startup_s']:g}"
        out.append(
            fig(
                f"wavebed run start-up (wall - simulation), {where}",
                t["median_startup_s"],
                "s",
                target,
            )
        )
        out.append(fig(f"wavebed run wall time, {where}", t["median_total_s"], "s"))
        out.append(fig(f"wavebed run CPU time, all processes, {where}", t["median_cpu_s"], "s"))
    return out


def transport_realtime(r: dict) -> list[Figure]:
    out = []
    for transport, s in r["summary"].items():
        where = f"{r['scenario']}, {transport}, {s['runs']} runs"
        out.append(fig(f"node lateness p99 (median), {where}", s["median_node_p99_us"], "µs"))
        out.append(fig(f"late packets, {where}", s["packets_late_all_runs"], "packets"))
        out.append(fig(f"clean runs (0 late, = virtual), {where}", s["clean_runs"], "runs"))
        out.append(fig(f"failed runs, {where}", s["failed_runs"], "runs"))
    out.append(fig("node p99 udp / zenoh (medians)", r["udp_over_zenoh_median_p99"], "ratio"))
    return out


def realtime_timing(r: dict) -> list[Figure]:
    t = r["targets"]
    out = []
    for role, s in r["sides"].items():
        where = f"{role}, {r['t_end']:g} s"
        within = 100 * s["within_0.5ms_fraction"]
        out.append(
            fig(
                f"ticks within 0.5 ms, {where}",
                within,
                "%",
                f">= {100 * t['within_0.5ms_fraction']:g}",
            )
        )
        out.append(
            fig(
                f"tick lateness p99, {where}",
                s["lateness_p99_us"],
                "µs",
                f"<= {t['lateness_p99_us']:g}",
            )
        )
        out.append(fig(f"tick lateness max, {where}", s["lateness_max_us"], "µs"))
        out.append(fig(f"deadline misses, {where}", s["deadline_misses"], "ticks"))
        out.append(
            fig(f"late packets, {where}", s["packets_late"], "packets", f"<= {t['packets_late']}")
        )
    out.append(
        fig("real time equals virtual time bit for bit", r["equals_virtual_time"], "", "== true")
    )
    return out


def transport_latency(r: dict) -> list[Figure]:
    backends = r["backends"]
    out = []
    for name, b in backends.items():
        out.append(fig(f"one-way latency p50, {name}", b["one_way_us"]["p50"], "µs"))
        out.append(fig(f"one-way latency p99, {name}", b["one_way_us"]["p99"], "µs"))
    udp = backends.get("udp")
    for name, b in backends.items():
        if udp and name != "udp":
            ratio = b["one_way_us"]["p50"] / udp["one_way_us"]["p50"]
            out.append(fig(f"p50 latency {name} / udp", ratio, "ratio"))
    return out


def rerun_overhead(r: dict) -> list[Figure]:
    ip = r["in_process"]
    out = [
        fig(
            "in-process wall time, Rerun save / off",
            ip["ratio"],
            "ratio",
            f"<= {ip['target_ratio']:g}",
        ),
        fig("Rerun logging cost, in process", ip["logging_us_per_tick"], "µs/tick"),
        fig("CLI end to end, Rerun save / off", r["cli_end_to_end"]["ratio"], "ratio"),
        fig("import rerun (once per process)", r["import_rerun_s"], "s"),
    ]
    for role, c in r["live_side_log"].items():
        out.append(fig(f"live side log, {role}", c["us_per_tick"], "µs/tick"))
    rt = r.get("realtime")
    if rt:
        for role in ("robot", "controller") if "save" in rt and "off" in rt else ():
            off, on = rt["off"][role], rt["save"][role]
            out.append(
                fig(
                    f"real time within 0.5 ms, {role}, Rerun save",
                    100 * on["within_0.5ms_fraction"],
                    "%",
                    ">= 99.9",
                )
            )
            if off["lateness_p99_us"]:
                ratio = on["lateness_p99_us"] / off["lateness_p99_us"]
                out.append(fig(f"real time lateness p99, {role}, save / off", ratio, "ratio"))
        live = rt.get("live_connect")
        if live:
            target = f"<= {live['target_ratio']:g}"
            name = "real time lateness p99, live logging (connect) / none, worst side"
            out.append(fig(name, live["p99_ratio"], "ratio", target))
            caused = live["late_packets_caused"]
            out.append(fig("late packets caused by live logging", caused, "packets", "== 0"))
        if "rrd_bytes_per_s" in rt:
            out.append(fig("real-time recording size", rt["rrd_bytes_per_s"] / 1e6, "MB/s"))
    return out


def delay_accuracy(r: dict) -> list[Figure]:
    out = []
    for row in r["rows"]:
        where = f"{row['scenario']} {row['channel']}, {row['mode']}"
        buffered = row["buffered"]
        out.append(fig(f"T_eff − T mean, {where}", row["error_mean_ms"], "ms"))
        out.append(
            fig(f"T_eff − T max, {where}", row["error_max_ms"], "ms", "< 1" if buffered else None)
        )
        out.append(
            fig(
                f"ticks with 0 <= T_eff − T < dt, {where}",
                100 * row["within_one_tick_fraction"],
                "%",
                ">= 100" if buffered else None,
            )
        )
        if "equals_in_process_fraction" in row:
            out.append(
                fig(
                    f"ticks with T_eff = in-process T_eff, {where}",
                    100 * row["equals_in_process_fraction"],
                    "%",
                    ">= 100" if buffered else None,
                )
            )
    for q in r["ratios"]:
        out.append(
            fig(
                f"mean |T_eff − T|, on arrival / buffered, {q['scenario']} {q['channel']}",
                q["ratio_on_arrival_over_buffered"],
                "ratio",
            )
        )
    return out


def realtime_vs_rtcheck(r: dict) -> list[Figure]:
    s, t = r["summary"], r["targets"]
    n = s["runs"]
    where = f"{n} x {r['t_end']:g} s {r['scenario']}"
    out = [
        fig("machine tick lateness p99, own loop (rtcheck)", s["machine_loop_p99_us"], "µs"),
        fig("machine wake-up latency p99, cyclictest", s["machine_cyclictest_p99_us"], "µs"),
        fig(
            f"node tick lateness p99 / machine loop p99, worst of {where}",
            s["worst_node_p99_over_loop_p99"],
            "ratio",
            None if s["target_ratio"] is None else f"<= {s['target_ratio']:.3g}",
        ),
        fig(
            f"runs with 0 late packets and = virtual time bit for bit, {where}",
            100 * s["clean_run_fraction"],
            "%",
            f">= {100 * t['clean_run_fraction']:g}",
        ),
        fig(f"late packets, all of {where}", s["packets_late_all_runs"], "packets"),
        fig(
            f"ticks within 0.5 ms, worst side of {where}",
            100 * s["worst_within_0.5ms_fraction"],
            "%",
        ),
        fig(f"runs with every node under SCHED_FIFO, {where}", s["runs_under_fifo"], "runs"),
    ]
    if s["median_node_p99_over_cyclictest_p99"] is not None:  # None: cyclictest did not run
        out.insert(
            3,
            fig(
                f"node p99 / cyclictest p99, median of {where}",
                s["median_node_p99_over_cyclictest_p99"],
                "ratio",
            ),
        )
    if "no_spin_over_spin_p99" in s:
        out.append(
            fig("node p99, --spin 0 / default spin (medians)", s["no_spin_over_spin_p99"], "ratio")
        )
        out.append(fig("late packets, --spin 0 runs", s["packets_late_no_spin_runs"], "packets"))
    return out


def memory_bounded(r: dict) -> list[Figure]:
    out = []
    for command in ("sim", "run"):
        if command not in r:
            continue
        c = r[command]
        short, long = c["short"], c["long"]
        name = f"wavebed {command}"
        out += [
            fig(f"peak RSS, {name} t_end = {short['t_end_s']:g} s", short["peak_rss_mib"], "MiB"),
            fig(f"peak RSS, {name} t_end = {long['t_end_s']:g} s", long["peak_rss_mib"], "MiB"),
            fig(
                f"peak RSS, {name} long / short run",
                c["ratio_long_to_short"],
                "ratio",
                f"<= {r['target_ratio']:g}",
            ),
        ]
    return out


def docker_realtime(r: dict) -> list[Figure]:
    """Each compose kind against the host in the same rounds."""
    out: list[Figure] = []
    target, rounds = r["targets"], len(r["rounds"])
    for kind, s in r["summary"].items():
        label = f"{kind}, {rounds} rounds of {r['t_end']:g} s {r['scenario']}"
        out.append(fig(f"median node tick lateness p99, {label}", s["median_node_p99_us"], "µs"))
        out.append(fig(f"worst node tick lateness p99, {label}", s["worst_node_p99_us"], "µs"))
        misses = s.get("median_deadline_misses")  # (not in results before 2026-12-23)
        if misses is not None:
            out.append(fig(f"median deadline misses, both sides, {label}", misses, "ticks"))
        for role, share in s.get("median_loop_cpu_share", {}).items():  # (from 2026-12-24)
            budget = s["rt_budget_share"].get(role)
            of = "" if budget is None else f" (its real-time budget {100 * budget:.0f} %)"
            out.append(fig(f"median {role} loop CPU{of}, {label}", 100 * share, "% of a core"))
        if not kind.startswith("docker"):
            continue
        bound: str | None = f"<= {target['docker_over_host_p99']:g}"
        same = s.get("p99_over_host_same_options")
        if same is not None:
            name = f"median p99 {kind} / host with the same options, {label}"
            out.append(fig(name, same, "ratio", bound))
            bound = None  # the target is the same options' ratio
        out.append(fig(f"median p99 {kind} / host, {label}", s["p99_over_host"], "ratio", bound))
        if "runs_held_back" in s:  # (absent from results before 2026-12-23 21:47)
            name = f"deadline misses, all runs, {kind} / host with the same options, {label}"
            misses = s["misses_over_host_same_options"]
            out.append(fig(name, misses, "ratio", f"<= {target['docker_over_host_p99']:g}"))
            name = f"runs with a node p99 over 0.5 ms (held back by its budget), {label}"
            out.append(fig(name, s["runs_held_back"], "", "== 0"))
        late = f"== {target['packets_late']}"
        out.append(fig(f"late packets, all runs, {label}", s["packets_late_all_runs"], "", late))
        equal = s["runs_equal_to_virtual_time"]
        out.append(fig(f"runs equal to virtual time, {label}", equal, "", f">= {rounds}"))
    return out


EXTRACTORS: dict[str, Callable[[dict], list[Figure]]] = {
    "sim_speed": sim_speed,
    "split_speed": split_speed,
    "realtime_timing": realtime_timing,
    "transport_latency": transport_latency,
    "rerun_overhead": rerun_overhead,
    "delay_accuracy": delay_accuracy,
    "realtime_vs_rtcheck": realtime_vs_rtcheck,
    "transport_realtime": transport_realtime,
    "memory_bounded": memory_bounded,
    "docker_realtime": docker_realtime,
}


def figures(name: str, result: dict) -> list[Figure]:
    return EXTRACTORS[name](result)


def _value(f: Figure) -> str:
    v = f["value"]
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        text = f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
        return f"{text} {f['unit']}".strip()
    return f"{v} {f['unit']}".strip()


def markdown(report: dict) -> str:
    """The results table: benchmark, figure, measured, target, met."""
    m = report["machine"]
    load = m.get("load_average_at_start")
    lines = [
        f"# wavebed benchmarks ({report['mode']} mode)",
        "",
        f"{report['started']}, commit {report['git']['commit'][:10]}"
        f"{' (uncommitted changes)' if report['git']['dirty'] else ''}, "
        f"{report['wall_s']:.0f} s in all.",
        "",
        f"Machine: {m.get('cpu_model', 'unknown CPU')}, {m['cpus']} CPUs "
        f"({m.get('cpus_usable')} usable), {m.get('memory_gb', '?')} GB, {m['platform']}, "
        f"Python {m['python']}; load average at start "
        f"{', '.join(f'{x:.2f}' for x in load) if load else 'n/a'}.",
        "",
        "| benchmark | figure | measured | target | met |",
        "|---|---|---|---|---|",
    ]
    notes = []
    for name, entry in report["benchmarks"].items():
        if entry["status"] != "ok":
            lines.append(f"| {name} | {entry['status']} | | | |")
            notes.append(f"- {name}: {entry['status']}: {entry.get('note', '')}")
            continue
        if entry.get("note"):
            notes.append(f"- {name}: {entry['note']}")
        for f in entry["figures"]:
            met = {True: "yes", False: "**no**", None: ""}[f["meets"]]
            figure = f["figure"].replace("|", "\\|")
            lines.append(f"| {name} | {figure} | {_value(f)} | {f['target'] or ''} | {met} |")
    lines += ["", "Commands (run by `python bench/run.py`):", ""]
    for entry in report["benchmarks"].values():
        if "command" in entry:
            load = entry.get("load_average_at_start")
            when = f", started {entry['started']}, load {load[0]:.1f}" if load else ""
            lines.append(f"- `{entry['command']}` ({entry['wall_s']:.1f} s{when})")
    if "delay_accuracy" in report["benchmarks"]:
        notes.append(
            "- delay_accuracy: T_eff is the age of the sample in use at each tick, T the "
            "requested delay at that tick. `realtime_on_arrival` is the real-time run with "
            "`--margin 0`: the proxy forwards each packet at its release instant and the "
            "receiver uses it at the first tick after it arrives, i.e. no playout buffer."
        )
    if notes:
        lines += ["", "Notes:", "", *notes]
    return "\n".join(lines) + "\n"
