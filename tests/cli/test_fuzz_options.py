"""The fuzz campaign over every option of every command (tests/cli/fuzz_helpers.py).

For each command, hypothesis draws a few of its options (from the parser itself, so a
new option is fuzzed too) with drawn values: numbers, words, paths (``/dev/zero``, a
folder, a missing file, a file of drawn bytes), endpoints, CPU lists. ``sim``, ``check``,
``sweep``, ``rtcheck``, ``export`` and ``scenarios`` run whole in this process (short
runs); ``run`` and the node commands run up to the moment they would start processes
or join a session (every check a run makes before it starts), since a drawn node alone
waits for peers that never come.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.cli import fuzz_helpers as fz
from wavebed.cli import commands, exits
from wavebed.cli.checks import BadOption
from wavebed.cli.node_args import node_options
from wavebed.cli.parser import build_parser
from wavebed.core.schema import ScenarioError
from wavebed.split.results.out_folder import OutInUse
from wavebed.transport.base import TransportSetupError

pytestmark = pytest.mark.slow

PARSER = build_parser()
COMMANDS = next(a for a in PARSER._actions if isinstance(a, argparse._SubParsersAction)).choices
SKIPPED = {"--help", "--version", "--joint-names", "--log-level"}
# values an option may not get here: a viewer spawned, a connection that waits
NOT_HERE = {"--rerun": ("spawn", "connect")}
NODE_COMMANDS = ("run", "robot", "controller", "netem")


def options_of(command: str) -> list[argparse.Action]:
    return [
        a
        for a in COMMANDS[command]._actions
        if a.option_strings and not set(a.option_strings) & SKIPPED
    ]


def option_values(work: Path) -> st.SearchStrategy[str]:
    paths = [
        "/dev/zero", str(work), str(work / "missing.json5"), str(work / "drawn.bin"),
        str(work / "new" / "out"), "", "-", "/",
    ]  # fmt: skip
    return st.one_of(
        fz.numbers(),
        st.sampled_from(paths),
        st.sampled_from(["tcp/127.0.0.1:7447", "udp/127.0.0.1:7448", "tcp/", "x", "a/b/c"]),
        st.sampled_from(["0,1,1", "0,1", "0,1,x", "9,9,9", "0,0,0", "T_M", "controller.K1"]),
        st.sampled_from(["off", "save", f"save={work / 'r.rrd'}", "local", "dask=", "csv"]),
        st.text(max_size=8),
    )


@st.composite
def drawn_options(draw, command: str, work: Path) -> list[str]:
    argv: list[str] = []
    actions = options_of(command)
    for action in draw(st.lists(st.sampled_from(actions), max_size=3)) if actions else []:
        flag = draw(st.sampled_from(action.option_strings))
        if action.nargs == 0:
            argv.append(flag)
            continue
        if action.choices and draw(st.booleans()):
            value = draw(st.sampled_from([*map(str, action.choices), "bogus"]))
        else:
            value = draw(option_values(work))
        if any(value.startswith(bad) for bad in NOT_HERE.get(flag, ())):
            continue
        argv.append(f"{flag}={value}")
    return argv


def base_argv(command: str, work: Path, n: int) -> tuple[list[str], list[str]]:
    """(the command's positional part and options that keep it short, what goes last)."""
    base = str(work / "base.toml")
    short = ["--set=t_end=0.02", "--set=dt=0.001"]
    return {
        "sim": (["sim", base, *short, "--no-figure", "--quiet", "--out", str(work / f"s{n}")], []),
        "check": (["check", base], []),
        "scenarios": (["scenarios"], []),
        "sweep": (
            ["sweep", base, *short, "--grid", "controller.K1=0.04,0.05", "--quiet", "--jobs=1"],
            [f"--out={work / f'sw{n}'}"],
        ),
        "rtcheck": (["rtcheck"], ["--seconds=0.05", "--no-cyclictest", "--rt=off"]),
        "export": (["export", str(work / "result"), "--format", "csv"], []),
        "view": (["view", str(work / "missing.rrd")], []),
        "merge": (["merge", str(work / "missing")], []),
    }.get(command, ([command, base, *short, "--out", str(work / f"n{n}")], []))


def checked_before_start(argv: list[str], capfd, work: Path) -> fz.Outcome:
    """A node command's every check before it would start (commands._run/_node up to
    the launch), as main reports them: one line, exit 2."""
    import contextlib
    import time

    capfd.readouterr()
    began, code = time.perf_counter(), 0
    with contextlib.chdir(work):
        try:
            args = PARSER.parse_args(argv)
            scenario, out = commands._load_run(args)
            options = node_options(args, scenario, out, "fuzz")
            if options.key_file is not None:
                from wavebed.split.protocol.keyfile import load_key

                load_key(options.key_file)
        except SystemExit as done:  # argparse: one line printed
            code = done.code if isinstance(done.code, int) else 2
        except (ScenarioError, BadOption, TransportSetupError, OutInUse) as err:
            code = exits.bad_input(str(err))
    captured = capfd.readouterr()
    return fz.Outcome(code, captured.out, captured.err, time.perf_counter() - began)


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    folder = tmp_path_factory.mktemp("options")
    (folder / "base.toml").write_text(fz.BASE_TOML)
    (folder / "drawn.bin").write_bytes(b"{mode: 'peer'}\n")
    done = subprocess.run(
        [sys.executable, "-m", "wavebed", "sim", str(folder / "base.toml"), "--no-figure",
         "--quiet", "--out", str(folder / "result")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    yield folder
    print(f"\nfuzz campaign: {sum(fz.COUNTS.values())} cases so far {fz.COUNTS}")


EXAMPLES = {"sim": 12, "check": 10, "scenarios": 1, "sweep": 5, "rtcheck": 6, "export": 6}
EXAMPLES |= {"view": 1, "merge": 4, "run": 30, "robot": 20, "controller": 20, "netem": 20}


@pytest.mark.parametrize("command", list(EXAMPLES))
def test_every_option_of_every_command_is_used_or_refused_in_one_line(work, capfd, command):
    count = []

    @fz.fuzz(EXAMPLES[command])
    @given(drawn_options(command, work))
    def case(drawn):
        count.append(1)
        head, tail = base_argv(command, work, len(count))
        argv = [*head, *drawn, *tail]
        if command in NODE_COMMANDS:
            outcome = checked_before_start(argv, capfd, work)
        else:
            outcome = fz.run(argv, capfd, work)
        if command == "merge" and outcome.code == 1:  # no single session: its own one line
            assert outcome.err.startswith("wavebed merge: error: ") and outcome.err.count("\n") == 1
            return
        fz.holds(outcome, argv)

    case()
    fz.record(f"options of {command}", len(count))
    few = not options_of(command)  # nothing to draw: hypothesis stops after one case
    assert len(count) >= (1 if few else EXAMPLES[command] * fz.SCALE)
