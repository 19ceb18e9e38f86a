"""Shared fixtures: paths, and an in-process scenario runner with a session cache.

A run is a pure function of its scenario (wavebed.inprocess is deterministic), so
tests that look at the same scenario with the same overrides share one run.
Runs are read-only: never modify the arrays of a cached run.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from wavebed.analysis.results import complete_signals, summarize
from wavebed.core.run import RawRun
from wavebed.core.scenario import Scenario
from wavebed.core.scenario_load import load_scenario
from wavebed.inprocess import simulate

ROOT = Path(__file__).resolve().parent.parent
# The nodes the tests start make and share a run key of their own, never the
# user's ~/.config/wavebed/key (wavebed.split.keyfile); subprocesses inherit it.
os.environ["XDG_CONFIG_HOME"] = tempfile.mkdtemp(prefix="wavebed-tests-config-")
atexit.register(shutil.rmtree, os.environ["XDG_CONFIG_HOME"], True)
SCENARIOS = ROOT / "scenarios"
OMNI_URDF = ROOT / "robot_side" / "urdf" / "phantom_omni.urdf"


@dataclass(frozen=True)
class Run:
    """One finished in-process run: scenario, raw run, complete signals, summary."""

    scenario: Scenario
    raw: RawRun
    sig: dict[str, np.ndarray]
    summary: dict[str, Any]

    @property
    def qd(self) -> np.ndarray:
        return self.raw.resolved.qd

    def error(self) -> np.ndarray:
        """|q − qd|∞ per tick, rad."""
        return np.max(np.abs(self.sig["q"] - self.qd), axis=1)

    def last(self, name: str, seconds: float) -> np.ndarray:
        """The last ``seconds`` of signal ``name``."""
        rows = max(1, int(round(seconds / self.scenario.dt)))
        return self.sig[name][-rows:]


def run_scenario_now(scenario: Scenario) -> Run:
    """Simulate in-process and analyse exactly as ``wavebed sim`` does."""
    raw = simulate(scenario)
    sig = complete_signals(raw)
    return Run(scenario, raw, sig, summarize(raw, sig))


_CACHE: dict[tuple[str, tuple[str, ...]], Run] = {}


def _run_cached(name: str, *overrides: str) -> Run:
    key = (name, overrides)
    if key not in _CACHE:
        _CACHE[key] = run_scenario_now(load_scenario(SCENARIOS / f"{name}.toml", overrides))
    return _CACHE[key]


@pytest.fixture(scope="session")
def run_scenario():
    """``run_scenario("paper_fig6", "t_end=5", ...)`` → Run (cached per session)."""
    return _run_cached


@pytest.fixture(scope="session")
def scenarios_dir() -> Path:
    return SCENARIOS


@pytest.fixture(scope="session")
def omni_urdf() -> Path:
    return OMNI_URDF
