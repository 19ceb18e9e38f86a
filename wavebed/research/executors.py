"""Where a sweep's runs execute: local worker processes or a Dask cluster
(docs/decisions/0009-sweeps-on-dask.md).

``--executor local`` (the default) runs the tasks in a ``spawn`` pool of
``--jobs`` processes on this machine. ``--executor dask`` starts a Dask
``LocalCluster`` of ``--jobs`` single-threaded worker processes;
``--executor dask=ADDRESS`` (e.g. ``dask=tcp://10.0.0.5:8786``) connects a
``distributed.Client`` to a running scheduler and uses its workers, on any
number of hosts (``--jobs`` is then ignored).

Either way each run is one task: ``run_point(task, scenario)`` with the
scenario loaded here, so workers need wavebed installed but not the scenario
file. Results come back as they finish (``as_completed``) and go to the one
``record`` callback, which appends the row to ``sweep.csv``: the client writes
each row exactly once. A worker that dies loses only the task it was running;
the scheduler gives that task to another worker (Dask's
``distributed.scheduler.allowed-failures``, 3 by default, before it gives up),
and its row is written when that copy finishes. Rows are in the order the runs
finished for both executors; compare sweeps by the row key (grid values, seed).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import signal
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from wavebed.core.scenario_load import load_scenario
from wavebed.core.schema import ScenarioError
from wavebed.research.sweep_task import Task, run_point, run_task

Record = Callable[[dict[str, Any]], None]
EXECUTORS = ("local", "dask")
CONNECT_TIMEOUT_S = 10
DASK_LOGGERS = ("distributed", "dask", "tornado", "bokeh")


@dataclass(frozen=True)
class Executor:
    """``local``, ``dask`` (a LocalCluster) or ``dask`` with a scheduler address."""

    kind: str = "local"
    address: str | None = None

    def __str__(self) -> str:
        return self.kind if self.address is None else f"{self.kind}={self.address}"


LOCAL = Executor()


def parse_executor(spec: str) -> Executor:
    """``local`` | ``dask`` | ``dask=SCHEDULER_ADDRESS`` → Executor; ScenarioError otherwise."""
    kind, sep, address = spec.partition("=")
    kind, address = kind.strip(), address.strip()
    if kind not in EXECUTORS:
        raise ScenarioError(f"--executor {spec!r}: expected local, dask or dask=SCHEDULER_ADDRESS")
    if sep and (kind != "dask" or not address):
        raise ScenarioError(
            f"--executor {spec!r}: only dask takes an address, e.g. dask=tcp://host:8786"
        )
    return Executor(kind, address or None)


def run_tasks(executor: Executor, todo: Sequence[Task], jobs: int, record: Record) -> None:
    """Run every task and hand each row to ``record`` once, in the order they finish."""
    if not todo:
        return
    if executor.kind == "dask":
        _run_dask(todo, executor.address, jobs, record)
    elif jobs <= 1 or len(todo) <= 1:
        for task in todo:
            record(run_task(task))
    else:
        _run_pool(todo, jobs, record)


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C


def _run_pool(todo: Sequence[Task], jobs: int, record: Record) -> None:
    pool = mp.get_context("spawn").Pool(min(jobs, len(todo)), initializer=_ignore_sigint)
    try:
        for row in pool.imap_unordered(run_task, todo):
            record(row)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()


def quiet_dask() -> int:
    """Dask's (distributed's) log level: ERROR (its start, shutdown and connection chatter
    hidden, the ``CommClosedError`` of a normal shutdown included) unless this process
    logs at DEBUG (``--log-level debug``), then DEBUG. distributed sets its own level
    (INFO) and handler when imported, so this runs after the import. Returns the level."""
    level = (
        logging.DEBUG if logging.getLogger().getEffectiveLevel() <= logging.DEBUG else logging.ERROR
    )
    for name in DASK_LOGGERS:
        logging.getLogger(name).setLevel(level)
    return level


def _run_dask(todo: Sequence[Task], address: str | None, jobs: int, record: Record) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ScenarioError(
            "--executor dask needs Dask distributed: pip install 'wavebed[dask]'"
        ) from None
    level = quiet_dask()
    cluster = None
    try:
        if address is None:
            cluster = LocalCluster(
                n_workers=min(jobs, len(todo)),
                threads_per_worker=1,
                processes=True,
                # its HTTP server on a free port: two sweeps at once never both want 8787
                dashboard_address="127.0.0.1:0",
                silence_logs=level,
            )
            client = Client(cluster)
        else:
            client = Client(address, timeout=CONNECT_TIMEOUT_S)
    except OSError as e:  # includes the connect timeout
        if cluster is not None:
            cluster.close()
        raise ScenarioError(
            f"--executor dask={address}: cannot reach the scheduler ({e})"
        ) from None
    futures = []
    try:
        for task in todo:
            scenario = load_scenario(task.scenario, task.all_overrides())
            futures.append(client.submit(run_point, task, scenario, pure=False))
        for future in as_completed(futures):
            record(future.result())
            future.release()  # a worker dying later has nothing of ours to recompute
    finally:
        client.cancel([f for f in futures if not f.done()])
        client.close()
        if cluster is not None:
            cluster.close()
