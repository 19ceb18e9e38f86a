"""docker/compose.dask.yaml end to end: a scheduler, two workers and a sweep client
give the rows of a local sweep (docs/decisions/0009-sweeps-on-dask.md)."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest

from tests.docker.helpers import DOCKER, compose_command, sh
from tests.split.helpers import ROOT

pytestmark = [pytest.mark.docker, pytest.mark.slow]

DASK_COMPOSE = DOCKER / "compose.dask.yaml"
DASK_SITE = DOCKER / "wheels" / "dask-site"
GRID = ["--set", "t_end=2", "--grid", "controller.K2=0.1:0.3:3", "--grid", "robot.damping=0.1,0.2"]
KEY = ("controller.K2", "robot.damping", "seed")


def _dask_site() -> Path:
    """Dask for the image's Python, installed once as the compose file's header says."""
    if not (DASK_SITE / "distributed").is_dir():
        platforms = ["manylinux2014_x86_64", "manylinux_2_17_x86_64", "manylinux_2_28_x86_64"]
        cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--target", str(DASK_SITE)]
        cmd += ["--only-binary=:all:", "--python-version", "3.11", "--implementation", "cp"]
        cmd += [arg for p in platforms for arg in ("--platform", p)]
        sh(*cmd, "dask[distributed]>=2024.1", timeout=600)
    return DASK_SITE


def _rows(path: Path) -> dict[tuple, dict[str, str]]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    table = {tuple(r[k] for k in KEY): r for r in rows}
    assert len(table) == len(rows), "a row was written twice"
    results = {
        k: {c: v for c, v in r.items() if c not in ("wall_s", "pid")} for k, r in table.items()
    }
    return results


@pytest.mark.slow
def test_a_sweep_on_the_compose_cluster_gives_the_local_rows(project, tmp_path):
    project.variables |= {"DASK_SITE": str(_dask_site()), "SWEEP_ARGS": " ".join(GRID)}
    base = [*compose_command()[:-2], "-f", str(DASK_COMPOSE)]
    try:
        done = sh(
            *base, "up", "--no-build", "--abort-on-container-exit", "--exit-code-from", "sweep",
            timeout=600, check=False, env=project.env(),
        )  # fmt: skip
        assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    finally:
        sh(*base, "down", "--remove-orphans", "--timeout", "5", check=False, env=project.env())
    got = _rows(project.results / f"{project.scenario}_sweep" / "sweep.csv")
    local = tmp_path / "local"
    cmd = [
        sys.executable,
        "-m",
        "wavebed.cli",
        "sweep",
        str(ROOT / "scenarios" / "paper_fig9.toml"),
    ]
    sh(*cmd, *GRID, "--jobs", "2", "--quiet", "--out", str(local), timeout=300, cwd=ROOT)
    want = _rows(local / "sweep.csv")
    assert len(want) == 6 and got == want  # (pids say nothing here: one per container)
