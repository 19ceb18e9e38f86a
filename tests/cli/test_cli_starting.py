"""Ctrl-C or SIGTERM while ``wavebed`` imports its modules ends it in one line, exit 130."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LINE = "wavebed: interrupted while starting: nothing was run or written"


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_a_signal_while_the_modules_are_imported_is_one_line_not_a_traceback(tmp_path, signum):
    # -X importtime writes a line as each import completes: once wavebed.cli.exits is
    # imported (by wavebed.cli.commands, under stops.exit_on_stop) the rest are being imported
    env = {**os.environ, "PYTHONPROFILEIMPORTTIME": "1"}
    cmd = [sys.executable, "-m", "wavebed.cli", "sim", "paper_fig6", "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if line.rstrip().endswith("wavebed.cli.exits"):
            proc.send_signal(signum)
            break
    rest = proc.stderr.read()
    proc.wait(timeout=60)
    told = [x for x in rest.splitlines() if not x.startswith("import time:")]
    assert proc.returncode == 130, rest[-2000:]
    assert told == [LINE]
    assert list(tmp_path.iterdir()) == []
