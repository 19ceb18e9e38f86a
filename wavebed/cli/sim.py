"""``wavebed sim``: a run in this process that ends as documented whenever it is stopped.

Ctrl-C and SIGTERM (the rule of :mod:`wavebed.core.stops`, docs/guide/exit-codes.md):

- before the first tick (loading, the model, the checks, building the blocks:
  regions where it may stop): one line says nothing was run or written; exit 130;
- in the loop (at a tick's edge, or inside a Python block): the ticks so far
  are written as a complete result (its ``ended_by``: interrupted); exit 130;
- after the loop (analysis, signals.npz, figure, summary.json: a holding
  region): the signal waits until the result is written whole, however many
  arrive (the first is told at once); exit 130, the
  summary's ``ended_by`` saying how the ticks ended (``finished`` when all ran).
  Rerun logging is skipped once a signal came.

A block that raises mid-run (or sends a vector of another width): its ticks
so far are written (``ended_by``: error, ``error`` in summary.json), one line
names the block, the tick and its error; exit 1 (``--log-level debug``
prints the traceback). $WAVEBED_PHASE_LOG gets the phases ``sim start``
(signals handled so), ``sim loaded``,
``sim loop`` (the first tick ran), ``sim saving`` and ``sim saved``.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
from collections.abc import Callable
from pathlib import Path

from wavebed.cli import exits
from wavebed.cli.checks import BadOption
from wavebed.core import stops
from wavebed.core.run import RawRun
from wavebed.core.scenario import Scenario
from wavebed.split.session.console import mark_phase

log = logging.getLogger(__name__)

NOTHING = "wavebed: interrupted before the first tick: nothing was run or written"
RAN = False  # a loop of this process ran (commands._interrupted: what a late stop says)
LoadRun = Callable[[argparse.Namespace], tuple[Scenario, Path]]


def sim(args: argparse.Namespace, load_run: LoadRun) -> tuple[int, Path | None]:
    """Run ``wavebed sim``: (exit code, its result folder, None when nothing was written)."""
    global RAN
    out: Path | None = None
    ran = False
    try:
        with stops.handling():
            with stops.stops_raise():
                mark_phase("sim", "start")
                scenario, out = load_run(args)
                mark_phase("sim", "loaded")
            raw = _loop(args, scenario, out)  # its model and blocks built in a region too
            RAN = ran = True
            if raw.steps == 0:  # stopped or failed at the first tick
                return _nothing(raw, out, args)
            with stops.holding(_say_held):
                return _save(args, scenario, raw, out), out
    except KeyboardInterrupt:
        if ran:  # after everything was written
            return exits.INTERRUPTED, out
        if out is not None:
            _nothing(None, out, args)
        print(NOTHING, file=sys.stderr)
        return exits.INTERRUPTED, None


def _loop(args: argparse.Namespace, scenario: Scenario, out: Path) -> RawRun:
    from wavebed import api
    from wavebed.core.chunks import JOURNAL
    from wavebed.native.loop import Unavailable

    show = sys.stderr.isatty() and not args.quiet and log.isEnabledFor(logging.INFO)
    try:
        raw = api.simulate(scenario, _progress(show), out / JOURNAL, args.engine)
    except Unavailable as why:  # --engine compiled only: auto takes the Python loop
        raise BadOption(f"--engine compiled: {why} (auto takes the Python loop)") from None
    if show:
        print(file=sys.stderr)
    return raw


def _save(args: argparse.Namespace, scenario: Scenario, raw: RawRun, out: Path):
    """The result written whole (signals held meanwhile), told, and the exit code."""
    from wavebed import api
    from wavebed.analysis.results import human_summary

    mark_phase("sim", "saving")
    result = api.finish(raw, out, figure=not args.no_figure)
    if args.rerun != "off" and stops.stopped() is None:
        from wavebed.cli.launch import default_run_name
        from wavebed.recording import log_sim

        log_sim(args.rerun, default_run_name(scenario), raw.resolved, out, args.rerun_every)
    elif args.rerun != "off":
        log.info("wavebed: not logged to Rerun: the run was interrupted")
    mark_phase("sim", "saved")
    if not args.quiet:
        print(human_summary(result.summary))
        print(f"  results in {out}/")
    if raw.failure is not None:
        log.debug("the traceback of %s:\n%s", raw.failure.block, raw.failure.traceback_text())
        _block_failed(raw, f"its ticks so far are in {out}/")
        return exits.FAILED
    if stops.stopped() is not None or result.exit_code == exits.INTERRUPTED:
        return exits.INTERRUPTED
    return exits.COMPLETE


def _nothing(raw: RawRun | None, out: Path, args: argparse.Namespace) -> tuple[int, None]:
    """No tick ran: nothing written (a folder made for this run and left empty is
    removed); one line; 1 a block's failure, else 130."""
    if args.out is None:
        with contextlib.suppress(OSError):  # only when empty: made for this run
            out.rmdir()
    if raw is not None and raw.failure is not None:
        log.debug("the traceback of %s:\n%s", raw.failure.block, raw.failure.traceback_text())
        _block_failed(raw, "no tick ran: nothing was written")
        return exits.FAILED, None
    if raw is not None:
        print(NOTHING, file=sys.stderr)
    return exits.INTERRUPTED, None


def _block_failed(raw: RawRun, where: str) -> None:
    assert raw.failure is not None
    print(
        f"wavebed sim: error: {raw.failure.line()}; {where} (the traceback: --log-level debug)",
        file=sys.stderr,
    )


def _progress(show: bool) -> Callable[[int, int], None]:
    """The loop's progress callback: the ``sim loop`` phase at tick 0, the percentage
    on stderr when ``show``."""
    marked: list[int] = []

    def progress(tick: int, steps: int) -> None:
        if not marked:
            marked.append(tick)
            mark_phase("sim", "loop")
        if show:
            print(
                f"\r  simulating: {100 * tick / steps:5.1f} %", end="", file=sys.stderr, flush=True
            )

    return progress


def _say_held(name: str) -> None:
    """Said at once when a signal comes during the save (os.write: safe in a handler;
    the hook of :func:`wavebed.core.stops.holding`)."""
    text = f"\nwavebed: {name}: the result is being written; it ends once it is whole\n"
    os.write(sys.stderr.fileno(), text.encode())
