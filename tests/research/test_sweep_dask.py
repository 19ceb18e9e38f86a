"""`wavebed sweep --executor dask`: the same rows as local processes, and a dead worker
loses only its task (docs/decisions/0009-sweeps-on-dask.md)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wavebed.cli.commands import main
from wavebed.core.schema import ScenarioError
from wavebed.research.executors import Executor, parse_executor

ROOT = Path(__file__).resolve().parent.parent.parent
FIG6 = ROOT / "scenarios" / "paper_fig6.toml"
FIG9 = ROOT / "scenarios" / "paper_fig9.toml"
DASK = Path(sys.executable).with_name("dask")
BOOKKEEPING = ("wall_s", "pid")  # where and how fast a run ran, not what it computed


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _by_key(rows: list[dict[str, str]], keys: tuple[str, ...]) -> dict[tuple, dict[str, str]]:
    table = {tuple(r[k] for k in keys): r for r in rows}
    assert len(table) == len(rows), "a row was written twice"
    return table


def _results(row: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in row.items() if k not in BOOKKEEPING}


def test_executor_specs_parse_and_bad_ones_name_the_problem():
    assert parse_executor("local") == Executor("local")
    assert parse_executor("dask") == Executor("dask")
    assert parse_executor("dask=tcp://10.0.0.5:8786") == Executor("dask", "tcp://10.0.0.5:8786")
    for bad in ("ray", "local=x", "dask="):
        with pytest.raises(ScenarioError, match="--executor"):
            parse_executor(bad)


@pytest.mark.slow
def test_a_local_cluster_of_two_workers_gives_the_local_sweep_row_for_row(tmp_path):
    argv = [
        "sweep",
        str(FIG6),
        "--set=t_end=1",
        "--grid=controller.K2=0.2:0.6:2",
        "--grid=delay.T1.value=0.1:0.3:2",
        "--seeds=2",
        "--jobs=2",
        "--quiet",
    ]
    assert main([*argv, f"--out={tmp_path / 'local'}"]) == 0
    assert main([*argv, "--executor=dask", f"--out={tmp_path / 'dask'}"]) == 0
    keys = ("controller.K2", "delay.T1.value", "seed")
    local = _by_key(_rows(tmp_path / "local" / "sweep.csv"), keys)
    dask = _by_key(_rows(tmp_path / "dask" / "sweep.csv"), keys)
    assert len(local) == 8 and local.keys() == dask.keys()
    for key, row in local.items():
        assert _results(dask[key]) == _results(row), key  # the same strings, bit for bit
    assert not {r["pid"] for r in dask.values()} & {str(os.getpid())}  # ran in the workers


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_clear_error(tmp_path, capsys):
    argv = ["sweep", str(FIG6), "--set=t_end=1", "--grid=controller.K2=0.2,0.4", "--quiet"]
    code = main([*argv, "--executor=dask=tcp://127.0.0.1:9", f"--out={tmp_path}"])
    assert code == 2
    assert "cannot reach the scheduler" in capsys.readouterr().err


def _start(cmd: list[str], log: Path) -> subprocess.Popen:
    """A dask process that imports this checkout's wavebed (as an installed worker would)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with open(log, "w") as err:
        return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, env=env)


@pytest.mark.slow
def test_killing_one_of_two_real_dask_workers_mid_sweep_still_writes_every_row_once(tmp_path):
    info = tmp_path / "scheduler.json"
    procs = [
        _start(
            [
                str(DASK),
                "scheduler",
                "--host=127.0.0.1",
                "--port=0",
                "--no-dashboard",
                f"--scheduler-file={info}",
            ],
            tmp_path / "scheduler.log",
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        workers = [
            _start(
                [
                    str(DASK),
                    "worker",
                    address,
                    "--nthreads=1",
                    "--no-nanny",
                    f"--name=w{i}",
                    "--no-dashboard",
                ],
                tmp_path / f"worker{i}.log",
            )
            for i in range(2)
        ]
        procs += workers
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        out = tmp_path / "sweep"
        sweep = subprocess.Popen(
            # t_end 30 s: a run takes ~0.12 s at 250x real time, so w0 is killed in the
            # middle of its next run (at t_end 2 s a run took 8 ms, shorter than the 20 ms
            # poll below: w0 had sometimes finished another before the kill)
            [sys.executable, "-m", "wavebed.cli", "sweep", str(FIG9), "--set=t_end=30",
             "--grid=controller.K2=0.1:0.3:3", "--grid=robot.damping=0.1,0.2,0.3",
             f"--executor=dask={address}", f"--out={out}"],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        procs.append(sweep)
        victim = workers[0]
        csv_path, deadline = out / "sweep.csv", time.monotonic() + 120
        while time.monotonic() < deadline and sweep.poll() is None:
            # kill w0 once it has finished a run, so it is busy with the next one
            rows = _rows(csv_path) if csv_path.exists() else []
            if any(r["pid"] == str(victim.pid) for r in rows):
                break
            time.sleep(0.02)
        assert sweep.poll() is None and len(rows) < 8, f"ended before the kill: {sweep.stderr}"
        victim.send_signal(signal.SIGKILL)
        before = len(rows)
        stdout, stderr = sweep.communicate(timeout=180)
        assert sweep.returncode == 0, stderr
        assert "9 runs (0 already done, 9 run now)" in stdout
        rows = _rows(csv_path)
        table = _by_key(rows, ("controller.K2", "robot.damping", "seed"))
        assert len(table) == 9 and all(r["ended_by"] == "finished" for r in rows)
        survivor = str(workers[1].pid)
        assert all(r["pid"] == survivor for r in rows[before:])  # the rest, lost task included
        assert "9/9" in stderr  # the progress bar kept counting
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.mark.slow
@pytest.mark.parametrize("quiet", [True, False])
def test_a_dask_sweep_prints_no_dask_logs_and_no_traceback(tmp_path, quiet):
    # every --executor dask printed ~45 lines of Dask logs ending in a CommClosedError
    # traceback, --quiet or not
    argv = ["sweep", str(FIG6), "--set=t_end=0.5", "--grid=controller.K2=0.2,0.3"]
    argv += ["--executor=dask", "--jobs=2", f"--out={tmp_path / 'sweep'}"]
    done = subprocess.run(
        [sys.executable, "-m", "wavebed", *argv, *(["--quiet"] if quiet else [])],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    if quiet:
        assert lines == []
    else:  # the progress bar, a line per 10 % when stderr is not a terminal
        assert lines and all(line.startswith("sweep [") for line in lines), lines


@pytest.mark.slow
def test_dask_logs_show_with_log_level_debug(tmp_path):
    argv = ["sweep", str(FIG6), "--set=t_end=0.5", "--grid=controller.K2=0.2,0.3", "--quiet"]
    argv += ["--executor=dask", "--jobs=1", f"--out={tmp_path / 'sweep'}", "--log-level=debug"]
    done = subprocess.run(
        [sys.executable, "-m", "wavebed", *argv],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "Scheduler" in done.stderr or "scheduler" in done.stderr  # asked for: shown
