"""The fuzz campaign: every input gets a correct run or one line (tests/cli/fuzz_helpers.py).

Hypothesis draws, derandomized (the same cases every run): ``--set`` keys and values over
the scenario schema, whole scenario files, the contents of the files a scenario names
(delay traces, reference CSVs, URDFs) and the values of every option of every command.
Each case runs ``wavebed.cli.commands.main`` in this process (short runs: t_end = 20
ticks) and must hold the property of :func:`fuzz_helpers.holds`; a few cases run the
installed command in a subprocess. The number of cases is printed at the end
(``pytest -s``) and asserted per test.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.cli import fuzz_helpers as fz
from tests.conftest import OMNI_URDF

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "base.toml").write_text(fz.BASE_TOML)
    yield folder
    print(f"\nfuzz campaign: {sum(fz.COUNTS.values())} cases {fz.COUNTS}")


def _sim(work: Path, n: int, overrides: list[str], extra: tuple[str, ...] = ()) -> list[str]:
    forced = [*overrides, "t_end=0.02", "dt=0.001"]
    return [
        "sim", str(work / "base.toml"), *(f"--set={o}" for o in forced),
        "--no-figure", "--quiet", "--out", str(work / f"sim{n}"), *extra,
    ]  # fmt: skip


def _checked_sim(argv: list[str], capfd, work: Path, names=()) -> None:
    outcome = fz.run(argv, capfd, work)
    fz.holds(outcome, argv, names)
    if outcome.code == 0:
        out = Path(argv[argv.index("--out") + 1])
        summary = json.loads((out / "summary.json").read_text())
        assert summary["ended_by"] == "finished" and summary["steps"] == 20, argv
        fz.means_what_it_says(summary, [a.removeprefix("--set=") for a in argv if "--set=" in a])


def test_any_set_of_scenario_keys_is_checked_or_refused_in_one_line(work, capfd):
    count = []

    @fz.fuzz(120)
    @given(fz.sets())
    def case(overrides):
        count.append(1)
        argv = ["check", str(work / "base.toml"), *(f"--set={o}" for o in overrides)]
        fz.holds(fz.run(argv, capfd, work), argv)

    case()
    fz.record("set keys, check", len(count))
    assert len(count) >= 120 * fz.SCALE


def test_any_set_of_scenario_keys_runs_as_set_or_is_refused_in_one_line(work, capfd):
    count = []

    @fz.fuzz(20)
    @given(fz.sets())
    def case(overrides):
        count.append(1)
        _checked_sim(_sim(work, len(count), overrides), capfd, work)

    case()
    fz.record("set keys, sim", len(count))
    assert len(count) >= 20 * fz.SCALE


@st.composite
def scenario_files(draw) -> str:
    """A scenario file: the base's lines, some dropped, and drawn dotted keys."""
    lines = [line for line in fz.BASE_TOML.splitlines() if draw(st.booleans()) or "[" in line]
    head = [f"{k} = {v}" for k, v in draw(st.lists(st.tuples(fz.keys(), fz.values()), max_size=4))]
    junk = draw(st.sampled_from(["", "[robot", "a = ", "\ufeff", "[[delay]]", "x = 1\nx = 2"]))
    return "\n".join([*head, *lines, junk]) + "\n"


def test_any_scenario_file_is_checked_or_refused_in_one_line(work, capfd):
    count = []

    @fz.fuzz(60)
    @given(scenario_files())
    def case(text):
        count.append(1)
        path = work / "drawn.toml"
        path.write_text(text)
        argv = ["check", str(path)]
        fz.holds(fz.run(argv, capfd, work), argv, [str(path)])

    case()
    fz.record("scenario files, check", len(count))
    assert len(count) >= 60 * fz.SCALE


def _rows(columns: int) -> st.SearchStrategy[str]:
    row = st.lists(fz.numbers(), min_size=columns, max_size=columns).map(",".join)
    return st.lists(row, max_size=6).map(lambda rows: "\n".join(["t,v", *rows]) + "\n")


def _contents(columns: int) -> st.SearchStrategy[bytes]:
    return st.one_of(
        _rows(columns).map(str.encode),
        st.binary(max_size=64),
        st.sampled_from([b"", b"\xff\xfe", b"0,0.1\n1", b"0,0.1,9\n", b"# only\n"]),
    )


NUMERIC_ATTR = re.compile(r'="(-?[0-9][-0-9.e]*)"')


@st.composite
def urdfs(draw) -> bytes:
    """The Omni's URDF with a few numbers replaced by drawn ones, or drawn bytes."""
    if draw(st.integers(0, 9)) == 0:
        return draw(st.binary(max_size=64))
    text = OMNI_URDF.read_text()
    spots = list(NUMERIC_ATTR.finditer(text))
    for _ in range(draw(st.integers(1, 3))):
        spot = spots[draw(st.integers(0, len(spots) - 1))]
        value = draw(fz.numbers())
        text = text[: spot.start(1)] + value + text[spot.end(1) :]
        spots = list(NUMERIC_ATTR.finditer(text))
    return text.encode()


NAMED = {
    "trace": (_contents(2), ['delay.T1.kind="trace"', "delay.T1.file={path}"]),
    "reference": (_contents(4), ['reference.kind="csv"', "reference.file={path}"]),
    "urdf": (urdfs(), ["robot.urdf={path}"]),
}


@pytest.mark.parametrize("kind", list(NAMED))
def test_any_named_file_is_used_or_refused_in_one_line_naming_it(work, capfd, kind):
    contents, template = NAMED[kind]
    count = []

    @fz.fuzz(25)
    @given(contents, st.booleans())
    def case(data, simulate):
        count.append(1)
        path = work / f"named_{kind}_{len(count)}.{'urdf' if kind == 'urdf' else 'csv'}"
        path.write_bytes(data)
        sets = [item.replace("{path}", json.dumps(str(path))) for item in template]
        if simulate:
            _checked_sim(_sim(work, 10_000 + len(count), sets), capfd, work, [path.name])
        else:
            argv = ["check", str(work / "base.toml"), *(f"--set={s}" for s in sets)]
            fz.holds(fz.run(argv, capfd, work), argv, [path.name])

    case()
    fz.record(f"named {kind} files", len(count))
    assert len(count) >= 25 * fz.SCALE


def test_the_installed_command_given_drawn_bytes_as_scenario_holds_the_property(work):
    count = []

    @fz.fuzz(4)
    @given(st.one_of(scenario_files().map(str.encode), st.binary(max_size=256)))
    def case(data):
        count.append(1)
        path = work / f"process_{len(count)}.toml"
        path.write_bytes(data)
        argv = ["sim", str(path), "--set=t_end=0.02", "--no-figure", "--quiet"]
        began = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-m", "wavebed", *argv],
            capture_output=True, text=True, timeout=fz.CASE_BOUND_S, cwd=work,
        )  # fmt: skip
        outcome = fz.Outcome(done.returncode, done.stdout, done.stderr, time.perf_counter() - began)
        fz.holds(outcome, argv, [str(path)])

    case()
    fz.record("scenario bytes, subprocess", len(count))
    assert len(count) >= 4 * fz.SCALE
