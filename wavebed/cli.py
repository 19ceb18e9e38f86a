"""The ``wavebed`` command line.

wavebed sim SCENARIO.toml [--out DIR] [--set KEY=VALUE ...]
wavebed check SCENARIO.toml [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from wavebed.schema import ScenarioError

EPILOG = """\
examples:
  wavebed sim scenarios/paper_fig6.toml
  wavebed sim scenarios/paper_fig9.toml --out results/fig9 --set t_end=5
  wavebed sim scenarios/paper_fig6.toml --set robot.urdf=panda --set controller.qd=[0.1]
  wavebed check scenarios/paper_fig8.toml
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wavebed",
        description="Robot control over delayed networks with scattering (wave) variables.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sim = sub.add_parser(
        "sim",
        help="run a scenario in one process (virtual time, deterministic)",
        description="Run a scenario in one process and write summary.json, signals.npz "
        "and figure.png to the output directory.",
    )
    _scenario_args(sim)
    sim.add_argument("--out", type=Path, help="result directory (default: results/<scenario name>)")
    sim.add_argument("--no-figure", action="store_true", help="skip figure.png")
    sim.add_argument("--quiet", action="store_true", help="print nothing but errors")
    check = sub.add_parser(
        "check",
        help="evaluate the theorems' conditions for a scenario",
        description="Say which of the paper's guarantees apply to a scenario, with the numbers.",
    )
    _scenario_args(check)
    return parser


def _scenario_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=Path, help="scenario TOML file (see scenarios/)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key with a TOML value, e.g. robot.damping=0.1 "
        "or robot.q0=[0,0.1,0]; repeatable",
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "sim":
            return _sim(args)
        return _check(args)
    except ScenarioError as err:
        print(f"wavebed: error: {err}", file=sys.stderr)
        return 2


def _sim(args: argparse.Namespace) -> int:
    from wavebed.config import load_scenario
    from wavebed.results import human_summary, write_run
    from wavebed.sim import simulate

    scenario = load_scenario(args.scenario, args.overrides)
    out = args.out or Path("results") / scenario.name
    show = sys.stderr.isatty() and not args.quiet
    raw = simulate(scenario, progress=_progress if show else None)
    if show:
        print(file=sys.stderr)
    summary = write_run(out, scenario, raw, figure=not args.no_figure)
    if not args.quiet:
        print(human_summary(summary))
        print(f"  results in {out}/")
    return 130 if raw.ended_by == "interrupted" else 0


def _progress(tick: int, steps: int) -> None:
    print(f"\r  simulating: {100 * tick / steps:5.1f} %", end="", file=sys.stderr, flush=True)


def _check(args: argparse.Namespace) -> int:
    from robot_side.robots import load_model
    from wavebed.check import render
    from wavebed.config import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    print(render(scenario, load_model(scenario.robot.urdf).nv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
