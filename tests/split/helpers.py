"""Helpers for tests that start real wavebed processes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def run_cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """`python -m wavebed.cli ARGS` in the project root, output captured."""
    return subprocess.run(
        [sys.executable, "-m", "wavebed.cli", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def load_signals(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "signals.npz") as data:
        return {k: data[k] for k in data.files}


def sim(scenario: Path, out: Path, overrides: list[str]) -> dict[str, np.ndarray]:
    """The in-process result of the same scenario."""
    done = run_cli("sim", str(scenario), "--out", str(out), "--quiet", "--no-figure", *overrides)
    assert done.returncode == 0, done.stderr
    return load_signals(out)
