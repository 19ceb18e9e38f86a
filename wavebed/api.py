"""The Python API: load a scenario, run it, get arrays back (docs/guide/python-api.md).

    import wavebed
    scenario = wavebed.load("paper_fig9", {"robot.damping": 0.02})
    result = wavebed.run(scenario)                   # in process; mode="split": 3 processes
    result.summary["status"], result.signals["q"]    # dict, numpy arrays by name
    result.check()["guarantees"]; result.figure(); result.to_parquet("fig9.parquet")
    result.to_csv("fig9.csv"); result.to_mat("fig9.mat")  # the files of wavebed export

The command line is a layer over these functions: ``wavebed sim`` is
:func:`run` in process with ``out``, ``wavebed check`` prints :func:`check`'s
text, and every command loads through :func:`load` and :func:`prepare`. A
split run from Python (``mode="split"``) is ``wavebed run`` in a child
process on the scenario as loaded here (written to a temporary TOML file),
in virtual time by default: the same bits as in process.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from wavebed.core import stops
from wavebed.core.resolved import ResolvedScenario
from wavebed.core.run import EndedBy, RawRun
from wavebed.core.scenario import Scenario
from wavebed.core.schema import ScenarioError
from wavebed.result import Result, read_signals, theorem_check

__all__ = ["BlockError", "Result", "check", "load", "prepare", "run", "scenario_path"]

MODES = ("inprocess", "split")


def scenario_path(name: str | Path) -> Path:
    """The file of a scenario given by path, or by the name of a shipped one ("paper_fig9")."""
    from wavebed.core.scenario_load import scenario_file

    return scenario_file(name)


def load(
    scenario: str | Path, overrides: Mapping[str, Any] | None = None, sets: tuple[str, ...] = ()
) -> Scenario:
    """Load a scenario by name or path; ``overrides`` as ``--set`` but Python values.

    ``{"robot.damping": 0.1, "controller.qd": [0.3, 0.2]}`` is ``--set
    robot.damping=0.1 --set controller.qd=[0.3,0.2]``; ``sets`` are ``--set``
    strings, applied first. ScenarioError (one line naming the key) if bad.
    """
    from wavebed.core.scenario_load import load_scenario

    values = {key: _plain(value) for key, value in (overrides or {}).items()}
    return load_scenario(scenario_path(scenario), list(sets), values)


def prepare(
    scenario: Scenario, streamed_to: Path | None = None, realtime: bool = False
) -> ResolvedScenario:
    """Every check a run needs before it starts (ScenarioError); the resolved scenario.

    The robot model and joint counts, the work of a tick and of the run
    (robot.substeps, wavebed/core/work.py), your own blocks under the block contract
    (wavebed/core/user_blocks.py), the sides' widths against each other, the
    delays against t_end and the memory of the run (``streamed_to``: a run
    streamed to this folder, docs/ARCHITECTURE.md "Streamed signals": a few chunks of memory, and
    its signals within the folder's free disk space). t_end = inf only in real
    time (``realtime``): it runs until stopped, so no disk bound is checked.
    """
    from controller_side import node as controller_node
    from netem.delay import scenario_delay
    from robot_side import node as robot_node
    from robot_side.robots import load_resolved
    from wavebed.core import user_blocks
    from wavebed.core.memory import check_run_disk, check_run_memory, resident_ticks
    from wavebed.core.work import check_work

    if scenario.open_ended and not realtime:
        raise ScenarioError(
            "t_end: inf (until stopped) runs only in real time (wavebed run --mode realtime, "
            "stopped with Ctrl-C); give sim and virtual time a number of seconds"
        )
    model, resolved = load_resolved(scenario)  # also checks the joint counts
    ticks = None if scenario.open_ended else scenario.steps
    check_work(scenario.robot.substeps, resolved.n, ticks)  # Ctrl-C within 1 s, a sane run
    robot_node.check_block(resolved, model)
    controller_node.check_block(resolved)
    robot, controller = robot_node.make_block(resolved, model), controller_node.make_block(resolved)
    user_blocks.check_sides(resolved, robot.ports, controller.ports)
    for channel in ("T1", "T2"):
        scenario_delay(scenario, channel)
    widths = robot.ports.widths(), controller.ports.widths()
    check_run_memory(resident_ticks(scenario.steps, streamed_to is not None), scenario.dt, *widths)
    if streamed_to is not None and not scenario.open_ended:
        check_run_disk(scenario.steps, scenario.dt, streamed_to, *widths)
    return resolved


def check(scenario: Scenario) -> dict[str, Any]:
    """The theorem check (``wavebed check``) as data: delay bounds, guarantees with their
    conditions, notes (what the theorems do not cover) and ``text``, what the command prints."""
    from robot_side.robots import load_resolved

    _, resolved = load_resolved(scenario)
    return theorem_check(resolved)


def run(
    scenario: Scenario | str | Path,
    overrides: Mapping[str, Any] | None = None,
    *,
    mode: str = "inprocess",
    out: str | Path | None = None,
    figure: bool = True,
    progress: Callable[[int, int], None] | None = None,
    split_options: tuple[str, ...] = (),
    force: bool = False,
) -> Result:
    """Run a scenario (a Scenario, or a name or path loaded with ``overrides``) to its end.

    mode ``inprocess`` (``wavebed sim``; writes ``out`` only when given) or
    ``split`` (``wavebed run``: netem, robot and controller as processes over
    Zenoh on loopback, virtual time unless ``split_options`` says
    ``("--mode", "realtime")``; without ``out`` it writes to a temporary folder,
    removed once its result is loaded: ``Result.out`` is None, the signals in memory).
    An ``out`` that holds another run's result is refused (OutInUse, a ValueError
    saying what it is) unless ``force``: then every file of that result is
    deleted first, as ``--force`` does (wavebed/split/results/out_folder.py).

    In process, Ctrl-C or SIGTERM in the loop ends the run at that tick (its Result
    has exit_code 130); during the analysis and save it waits until they are done
    (exit_code 130, ``ended_by`` as the ticks ended); a block that raises mid-run
    raises :class:`BlockError` once the ticks before are analysed (and written).
    """
    if not isinstance(scenario, Scenario):
        scenario = load(scenario, overrides)
    elif overrides:
        raise ValueError("overrides go with a scenario name or path, not a loaded Scenario")
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    folder = None if out is None else Path(out)
    realtime = mode == "split" and "realtime" in split_options  # ("--mode", "realtime")
    # both modes stream to disk (docs/ARCHITECTURE.md "Streamed signals")
    resolved = prepare(scenario, folder, realtime)
    if folder is not None:
        from wavebed.split.results.out_folder import claim_out

        claim_out(folder, force)  # before anything starts
    if mode == "split":
        options = (*split_options, "--force") if force else split_options
        return _run_split(scenario, resolved, out, figure, options)
    from wavebed.core.chunks import JOURNAL

    with stops.handling():  # Ctrl-C: the ticks so far; during the save, after it
        raw = simulate(scenario, progress, None if folder is None else folder / JOURNAL)
        if raw.steps == 0 and raw.ended_by == EndedBy.INTERRUPTED:
            raise KeyboardInterrupt("before the first tick: nothing was run or written")
        with stops.holding():
            result = finish(raw, folder, figure)
        if stops.stopped() is not None and result.exit_code == 0:
            result.exit_code = 130
    if raw.failure is not None:
        raise BlockError(raw.failure.line(), result) from raw.failure.error
    return result


class BlockError(RuntimeError):
    """A block raised mid-run (in process): the run ended there, its ticks so far
    analysed (and written to ``out`` when given) in ``result`` (exit_code 1,
    ``summary["ended_by"] == "error"``, ``summary["error"]``); the block's own
    exception is ``__cause__``; the message names the block, the tick and the error."""

    def __init__(self, message: str, result: Result):
        super().__init__(message)
        self.result = result


def finish(raw: RawRun, out: Path | None, figure: bool = True) -> Result:
    """Analyse an in-process run into a Result; its folder written when ``out`` is given.

    ``exit_code``: 0 a complete run, 130 interrupted, 1 a block's error (README
    "Exit codes")."""
    from wavebed.analysis.results import _clean, complete_signals, summarize, write_run

    signals = None  # written: read back from signals.npz when asked for
    if out is not None:
        summary = json.loads(json.dumps(_clean(write_run(out, raw, figure=figure))))
    else:
        signals = complete_signals(raw)
        summary = json.loads(json.dumps(_clean(summarize(raw, signals))))
    code = EXIT_CODES.get(raw.ended_by, 0)
    return Result(raw.resolved.scenario, raw.resolved, summary, signals, out, code)


EXIT_CODES = {EndedBy.INTERRUPTED: 130, EndedBy.ERROR: 1}


def simulate(
    scenario: Scenario,
    progress: Callable[[int, int], None] | None = None,
    journal: Path | None = None,
    engine: str = "auto",
) -> RawRun:
    """The raw in-process run (before analysis: :func:`finish`), ``progress(tick, steps)``;
    ``journal``: its signals streamed to chunk files in that folder (docs/ARCHITECTURE.md "Streamed
    signals");
    ``engine``: auto, compiled or python (wavebed.core.run.ENGINES); Ctrl-C and SIGTERM
    by the rule of wavebed.core.stops (its handlers: the caller's)."""
    from wavebed import inprocess

    return inprocess.simulate(scenario, progress=progress, journal=journal, engine=engine)


def _run_split(
    scenario: Scenario,
    resolved: ResolvedScenario,
    out: str | Path | None,
    figure: bool,
    options: tuple[str, ...],
) -> Result:
    """``wavebed run`` in a child process on the scenario written as TOML; its Result
    (without ``out``: read into memory, and its temporary folder removed)."""
    if out is not None:
        return _split_into(scenario, resolved, Path(out), figure, options)
    with tempfile.TemporaryDirectory(prefix="wavebed-") as tmp:
        result = _split_into(scenario, resolved, Path(tmp), False, options)
        result.loaded, result.out = read_signals(Path(tmp)), None
    return result


def _split_into(
    scenario: Scenario, resolved: ResolvedScenario, folder: Path, figure: bool, options
) -> Result:
    with tempfile.TemporaryDirectory(prefix="wavebed-scenario-") as tmp:
        file = Path(tmp) / f"{scenario.name}.toml"
        file.write_text(to_toml(scenario.to_dict()), encoding="utf-8")
        cmd = [sys.executable, "-m", "wavebed.cli", "run", str(file), "--out", str(folder)]
        cmd += ["--quiet", "--rerun", "off", *(() if figure else ("--no-figure",)), *options]
        done = subprocess.run(cmd, capture_output=True, text=True)
    if not (folder / "summary.json").is_file():
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"wavebed run ended with exit {done.returncode}: {last}")
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    return Result(scenario, resolved, summary, None, folder, done.returncode)


def _plain(value: Any) -> Any:
    """A Python value as the TOML reader gives it: lists, floats, ints, strings, tables."""
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def to_toml(data: Mapping[str, Any]) -> str:
    """A scenario's plain data (Scenario.to_dict) as TOML that loads back to the same values."""
    lines = [f"{key} = {_toml_value(v)}" for key, v in data.items() if not isinstance(v, dict)]
    for key, value in data.items():
        if isinstance(value, dict):
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no TOML form for {type(value).__name__}")
