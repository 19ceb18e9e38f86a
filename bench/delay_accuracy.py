"""Delay accuracy: the effective delay each receiver saw against the requested one.

    python bench/delay_accuracy.py [--quick] [--t-end 10] [--rt-t-end 10] [--out PATH]

Requested: T1(t), T2(t) of the scenario at the receive tick (signals.npz
``T1``, ``T2``). Effective: the age of the sample in use, (tick − its send
tick)·dt (``T1_effective``, ``T2_effective``). Four ways to run the same
scenario, the first three with the playout buffer:

- ``in_process``: ``wavebed sim``; by the release rule the error
  T_eff − T is in [0, dt) at every tick (one tick of quantisation);
- ``split_virtual``: ``wavebed run`` (three processes over Zenoh, virtual
  time): the same, and bit for bit the in-process T_eff;
- ``realtime_buffered``: ``wavebed run --mode realtime`` (1 kHz, playout
  margin 5 ms; or the run of ``--realtime-buffered DIR``): equal to the
  in-process T_eff at every tick as long as no packet is late;
- ``realtime_on_arrival`` (no playout buffer): the same real-time run with
  ``--margin 0``: the proxy forwards each packet at its release instant, the
  instant a plain delay emulator would, so it always reaches the receiver
  after its release tick has begun, and the receiver uses it at the first
  tick after it arrives: what a receiver that uses each packet on arrival sees
  at 1 kHz. The buffer then holds nothing (it can only hold a packet that
  arrives while the receiver is still late on the tick before, up to its
  tick lateness). What it measures: transport latency and scheduling jitter
  added to the requested delay, tick by tick.

Per mode and channel: error mean, p50, p99, min and max (ms), the fraction
of ticks with 0 ≤ error < dt (target 1.0 with the buffer) and the fraction
equal to the in-process T_eff; and, measured in the same run of this bench,
the ratio of the mean |error| on arrival to that with the buffer. Writes
bench/results/delay_accuracy.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TARGETS = {"within_one_tick_fraction": 1.0, "equals_in_process_fraction": 1.0}
BUFFERED = ("in_process", "split_virtual", "realtime_buffered")


def _run(args: list[str], out: Path) -> dict[str, np.ndarray]:
    cmd = [sys.executable, "-m", "wavebed.cli", *args, "--quiet", "--out", str(out)]
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, timeout=600)
    return _load(out)


def _load(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "signals.npz") as data:
        return {k: data[k] for k in ("T1", "T2", "T1_effective", "T2_effective")}


def stats(sig: dict, ch: str, dt: float, reference: dict | None) -> dict:
    """Error statistics of one channel, over the ticks that had a sample in use."""
    eff, req = sig[f"{ch}_effective"], sig[ch]
    ok = np.isfinite(eff)
    err = (eff - req)[ok]
    row = {
        "ticks": int(ok.sum()),
        "error_mean_ms": float(np.mean(err)) * 1e3,
        "error_p50_ms": float(np.percentile(err, 50)) * 1e3,
        "error_p99_ms": float(np.percentile(err, 99)) * 1e3,
        "error_min_ms": float(np.min(err)) * 1e3,
        "error_max_ms": float(np.max(err)) * 1e3,
        "abs_error_mean_ms": float(np.mean(np.abs(err))) * 1e3,
        # a tick of slack in floating point: T_eff is a whole number of ticks
        "within_one_tick_fraction": float(np.mean((err >= -1e-9) & (err < dt - 1e-9))),
    }
    if reference is not None:
        rows = min(len(eff), len(reference[f"{ch}_effective"]))
        a, b = eff[:rows], reference[f"{ch}_effective"][:rows]
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        row["equals_in_process_fraction"] = float(np.mean(same))
        extra = (a - b)[np.isfinite(a) & np.isfinite(b)]
        row["extra_over_in_process_mean_ms"] = float(np.mean(extra)) * 1e3 if extra.size else None
        row["extra_over_in_process_max_ms"] = float(np.max(extra)) * 1e3 if extra.size else None
    return row


def measure(
    scenario: str, t_end: float, rt_t_end: float | None, tmp: Path, reuse: Path | None = None
) -> list[dict]:
    """Rows for one scenario; real time only if rt_t_end. ``reuse``: the result
    directory of a buffered real-time run of this scenario (realtime_timing --keep)."""
    path = str(ROOT / "scenarios" / f"{scenario}.toml")
    runs = {
        "in_process": ["sim", path, "--no-figure", f"--set=t_end={t_end}"],
        "split_virtual": ["run", path, f"--set=t_end={t_end}"],
    }
    if rt_t_end:
        realtime = ["run", path, f"--set=t_end={rt_t_end}", "--mode", "realtime"]
        if reuse is None:
            runs["realtime_buffered"] = [*realtime, "--margin", "0.005"]
        runs["realtime_on_arrival"] = [*realtime, "--margin", "0"]
    dirs = {mode: tmp / f"{scenario}-{mode}" for mode in runs}
    sigs = {mode: _run(args, dirs[mode]) for mode, args in runs.items()}
    if rt_t_end and reuse is not None:
        dirs["realtime_buffered"] = reuse
        sigs["realtime_buffered"] = _load(reuse)
    summaries = {mode: json.loads((d / "summary.json").read_text()) for mode, d in dirs.items()}
    dt = float(summaries["in_process"]["dt"])
    refs = {t_end: sigs["in_process"]}  # the in-process T_eff for each run length

    def reference(mode: str) -> dict:
        length = float(summaries[mode]["t_end_requested"])
        if length not in refs:
            refs[length] = _run(
                ["sim", path, "--no-figure", f"--set=t_end={length}"], tmp / f"{scenario}-{length}"
            )
        return refs[length]

    rows = []
    for mode in ("in_process", "split_virtual", "realtime_buffered", "realtime_on_arrival"):
        if mode not in sigs:
            continue
        for ch in ("T1", "T2"):
            row = {"scenario": scenario, "mode": mode, "channel": ch, "buffered": mode in BUFFERED}
            ref = None if mode == "in_process" else reference(mode)
            row.update(stats(sigs[mode], ch, dt, ref))
            split = summaries[mode].get("split")
            if split:  # T1 is received by the controller, T2 by the robot
                side = split["controller" if ch == "T1" else "robot"]
                row["packets_late"] = side.get("packets_late")
                row["t_end"] = summaries[mode]["t_end"]
            rows.append(row)
    return rows


def ratios(rows: list[dict]) -> list[dict]:
    """Mean |error| on arrival over mean |error| with the buffer, same bench run."""
    out = []
    for r in rows:
        if r["mode"] != "realtime_on_arrival":
            continue
        buf = next(
            b
            for b in rows
            if b["mode"] == "realtime_buffered"
            and b["scenario"] == r["scenario"]
            and b["channel"] == r["channel"]
        )
        out.append(
            {
                "scenario": r["scenario"],
                "channel": r["channel"],
                "on_arrival_abs_error_mean_ms": r["abs_error_mean_ms"],
                "buffered_abs_error_mean_ms": buf["abs_error_mean_ms"],
                "ratio_on_arrival_over_buffered": r["abs_error_mean_ms"] / buf["abs_error_mean_ms"]
                if buf["abs_error_mean_ms"]
                else None,
            }
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="paper_fig9 only, 2 s and 1.5 s")
    parser.add_argument("--t-end", type=float, default=10.0, help="s, in-process and virtual")
    parser.add_argument("--rt-t-end", type=float, default=10.0, help="s, each real-time run")
    parser.add_argument("--scenarios", default="paper_fig6,paper_fig9")
    parser.add_argument("--out", type=Path, default=ROOT / "bench/results/delay_accuracy.json")
    parser.add_argument(
        "--realtime-buffered",
        type=Path,
        metavar="DIR",
        help="reuse this buffered real-time run of the last scenario (realtime_timing --keep)",
    )
    args = parser.parse_args()
    if args.quick:
        args.t_end, args.rt_t_end, args.scenarios = 1.5, 1.5, "paper_fig9"
    names = args.scenarios.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for i, name in enumerate(names):  # real time on the last (time-varying) one only
            last = i == len(names) - 1
            rt = args.rt_t_end if last else None
            reuse = args.realtime_buffered if last else None
            rows += measure(name, args.t_end, rt, Path(tmp), reuse)
    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "t_end": args.t_end,
        "realtime_t_end": args.rt_t_end,
        "targets": TARGETS,
        "rows": rows,
        "ratios": ratios(rows),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(
        f"{'scenario':11} {'mode':20} {'ch':3} {'mean':>6} {'p99':>6} {'max':>6} ms "
        f"{'<1 tick':>8} {'= in-proc':>9} late"
    )
    for r in rows:
        same = r.get("equals_in_process_fraction")
        print(
            f"{r['scenario']:11} {r['mode']:20} {r['channel']:3} {r['error_mean_ms']:6.2f} "
            f"{r['error_p99_ms']:6.2f} {r['error_max_ms']:6.2f}    "
            f"{100 * r['within_one_tick_fraction']:7.2f}% "
            f"{'' if same is None else f'{100 * same:8.2f}%'} {r.get('packets_late', '')}"
        )
    for q in result["ratios"]:
        print(
            f"{q['scenario']} {q['channel']}: mean |error| on arrival / buffered = "
            f"{q['ratio_on_arrival_over_buffered']:.2f}"
        )
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
