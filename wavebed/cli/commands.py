"""The ``wavebed`` command line.

wavebed sim SCENARIO.toml [--out DIR] [--set KEY=VALUE ...]
wavebed check SCENARIO.toml [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from wavebed.core.schema import ScenarioError
from wavebed.split.session import DEFAULT_ENDPOINT

EPILOG = """\
examples:
  wavebed sim scenarios/paper_fig6.toml
  wavebed sim scenarios/paper_fig9.toml --out results/fig9 --set t_end=5
  wavebed sim scenarios/paper_fig6.toml --set robot.urdf=panda --set robot.q0=[0]
      --set controller.K2=0.4 --set controller.qd=[0.1]   (one value: every joint)
  wavebed run scenarios/paper_fig9.toml --mode realtime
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
    _rerun_arg(sim, "OUT/run.rrd")
    run = sub.add_parser(
        "run",
        help="run a scenario as three processes (robot, controller, netem) over Zenoh",
        description="Start the netem proxy, the robot and the controller as separate "
        "processes talking only through Zenoh, wait for them, and write the same result "
        "files as `sim` plus each process's log.",
    )
    _scenario_args(run)
    _node_args(run, endpoints=False)
    for role, text in NODE_HELP.items():
        node = sub.add_parser(role, help=text, description=text)
        _scenario_args(node)
        _node_args(node, endpoints=True)
    check = sub.add_parser(
        "check",
        help="evaluate the theorems' conditions for a scenario",
        description="Say which of the paper's guarantees apply to a scenario, with the numbers.",
    )
    _scenario_args(check)
    view = sub.add_parser(
        "view",
        help="open a finished run's Rerun recording (DIR/run.rrd, or every DIR/*.rrd)",
        description="Open a run saved with --rerun save in the Rerun viewer.",
    )
    view.add_argument("path", type=Path, help="a result directory or an .rrd file")
    from wavebed.cli import research as research_cli

    research_cli.add_commands(sub, _scenario_args)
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


NODE_HELP = {
    "robot": "run the robot side alone (connects to the netem proxy)",
    "controller": "run the controller side alone (connects to the netem proxy)",
    "netem": "run the netem proxy alone (robot and controller connect to it)",
}


def _rerun_arg(parser: argparse.ArgumentParser, saved: str) -> None:
    from wavebed.recording.record import parse_sink

    parser.add_argument(
        "--rerun",
        type=parse_sink,
        default="off",
        metavar="{off,spawn,connect[=URL],save[=PATH]}",
        help="log to Rerun: off (default); spawn a viewer; connect to one "
        f"(default rerun+http://127.0.0.1:9876/proxy); save an .rrd (default {saved})",
    )


def _node_args(parser: argparse.ArgumentParser, endpoints: bool) -> None:
    _rerun_arg(parser, "OUT/run.rrd; a node alone: OUT/<role>.rrd")
    parser.add_argument(
        "--mode",
        choices=("virtual", "realtime"),
        default="virtual",
        help="virtual: deterministic, as fast as possible (default); realtime: 1 tick per dt "
        "of wall clock",
    )
    parser.add_argument(
        "--run", help="run name shared by the three processes (default: the scenario name)"
    )
    parser.add_argument(
        "--out", type=Path, help="result directory (default: results/<scenario name>)"
    )
    parser.add_argument(
        "--zenoh-config", help="a Zenoh json5 config file applied first (TLS, auth, ACL)"
    )
    parser.add_argument(
        "--key-file",
        type=Path,
        help="the run key shared by the three processes (default $XDG_CONFIG_HOME/wavebed/key, "
        "made on first use, mode 0600; copy it to another host)",
    )
    parser.add_argument(
        "--peer-timeout", type=float, default=30.0, help="s to wait for the peers (default 30)"
    )
    parser.add_argument(
        "--margin",
        type=float,
        default=0.005,
        help="real time: s before its release tick that netem forwards a packet (default 0.005)",
    )
    parser.add_argument("--quiet", action="store_true", help="no status lines")
    if endpoints:
        parser.add_argument(
            "--no-merge",
            action="store_true",
            help="do not write the merged results when both sides are done (wavebed run merges)",
        )
        parser.add_argument(
            "--listen", action="append", default=[], help="Zenoh endpoint to listen on"
        )
        parser.add_argument(
            "--connect",
            action="append",
            default=[],
            help=f"Zenoh endpoint to connect to (robot/controller default {DEFAULT_ENDPOINT})",
        )


def _node_options(args: argparse.Namespace, scenario, default_run: str):
    from wavebed.split.session import NodeOptions

    listen = tuple(getattr(args, "listen", ()) or ())
    connect = tuple(getattr(args, "connect", ()) or ())
    if args.command == "netem" and not listen:
        listen = (DEFAULT_ENDPOINT,)
    if args.command in ("robot", "controller") and not connect:
        connect = (DEFAULT_ENDPOINT,)
    return NodeOptions(
        mode=args.mode,
        run=args.run or default_run,
        listen=listen,
        connect=connect,
        zenoh_config=args.zenoh_config,
        key_file=args.key_file,
        out=args.out or Path("results") / scenario.name,
        peer_timeout=args.peer_timeout,
        margin=args.margin,
        status=not args.quiet,
        merge=not getattr(args, "no_merge", False),
        rerun=args.rerun,
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "sim":
            return _sim(args)
        if args.command == "run":
            return _run(args)
        if args.command in NODE_HELP:
            return _node(args)
        if args.command == "view":
            from wavebed.recording.record import view

            return view(args.path)
        if args.command in ("sweep", "compare", "bench"):
            from wavebed.cli import research as research_cli

            return research_cli.main(args)
        return _check(args)
    except ScenarioError as err:
        print(f"wavebed: error: {err}", file=sys.stderr)
        return 2


def _sim(args: argparse.Namespace) -> int:
    from wavebed.analysis.results import human_summary, write_run
    from wavebed.core.scenario import load_scenario
    from wavebed.inprocess import simulate

    scenario = load_scenario(args.scenario, args.overrides)
    out = args.out or Path("results") / scenario.name
    show = sys.stderr.isatty() and not args.quiet
    raw = simulate(scenario, progress=_progress if show else None)
    if show:
        print(file=sys.stderr)
    summary = write_run(out, scenario, raw, figure=not args.no_figure)
    if args.rerun != "off":
        from wavebed.cli.launch import default_run_name
        from wavebed.recording.record import log_sim

        log_sim(args.rerun, default_run_name(scenario), scenario, raw.model, out)
    if not args.quiet:
        print(human_summary(summary))
        print(f"  results in {out}/")
    return 130 if raw.ended_by == "interrupted" else 0


def _run(args: argparse.Namespace) -> int:
    from wavebed.analysis.results import human_summary
    from wavebed.cli.launch import default_run_name, run_split
    from wavebed.core.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    options = _node_options(args, scenario, default_run_name(scenario))
    code = run_split(args.scenario, args.overrides, options)
    summary_path = options.out / "summary.json"
    if summary_path.exists() and not args.quiet:
        import json

        print(human_summary(json.loads(summary_path.read_text())))
        print(f"  results in {options.out}/")
    return code


def _node(args: argparse.Namespace) -> int:
    from wavebed.cli.launch import run_node
    from wavebed.core.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    return run_node(args.command, scenario, _node_options(args, scenario, scenario.name))


def _progress(tick: int, steps: int) -> None:
    print(f"\r  simulating: {100 * tick / steps:5.1f} %", end="", file=sys.stderr, flush=True)


def _check(args: argparse.Namespace) -> int:
    from robot_side.robots import load_model
    from wavebed.analysis.check import render
    from wavebed.core.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    print(render(scenario, load_model(scenario.robot.urdf).nv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
