"""The real-time budget of this process's cgroup, and whether a loop fits it
(docs/decisions/0006-realtime-budgets.md).

With cgroup v1 and CONFIG_RT_GROUP_SCHED the kernel gives each cgroup
``cpu.rt_runtime_us`` µs of SCHED_FIFO time per ``cpu.rt_period_us`` on each
CPU (Docker's ``cpu_rt_runtime``; the root group's is the system-wide
``sched_rt_runtime_us``, 95 % by default). A tick loop is one thread on one
CPU: once it has used its group's runtime in a period it is held back for the
rest of it, and ticks start late (deadline misses; a packet stays on time
while the hold is shorter than the margin). So a node compares its loop's
CPU share (:func:`wavebed.split.realtime.tick_timing.loop_cpu`) with its budget and
says so at its end when the loop used nearly all of it: what to give it
(``WAVEBED_RT_<ROLE>_US``, docker/run.sh) is then a measured figure.

Where there is no such budget (cgroup v2, a kernel without RT group
scheduling, an unlimited runtime of −1) :func:`rt_budget_share` is None.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

CGROUP_ROOT = Path("/sys/fs/cgroup")
NEAR_BUDGET = 0.9  # a loop that used more than this fraction of its budget is named


def rt_budget_share(
    proc_cgroup: Path = Path("/proc/self/cgroup"), root: Path = CGROUP_ROOT
) -> float | None:
    """This process's cgroup's SCHED_FIFO runtime per period, as a share of one CPU."""
    for folder in _cpu_groups(proc_cgroup, root):
        try:
            runtime = int((folder / "cpu.rt_runtime_us").read_text())
            period = int((folder / "cpu.rt_period_us").read_text())
        except (OSError, ValueError):
            continue
        return None if runtime < 0 or period <= 0 else runtime / period
    return None


def _cpu_groups(proc_cgroup: Path, root: Path) -> list[Path]:
    """Where this process's cgroup v1 ``cpu`` group may be: its path under the
    controller's mount (a host), then the mount itself (a container's namespace
    mounts its own group there)."""
    try:
        lines = proc_cgroup.read_text().splitlines()
    except OSError:
        return []
    folders = []
    for line in lines:
        _, controllers, path = [*line.split(":", 2), "", ""][:3]
        if "cpu" not in controllers.split(","):
            continue
        for mount in (root / controllers, root / "cpu", root / "cpu,cpuacct"):
            folders += [mount / path.lstrip("/"), mount]
    return folders


def budget_warning(
    role: str, loop_share: float | None, scheduling: dict[str, Any] | None
) -> str | None:
    """One line when a SCHED_FIFO loop used more than NEAR_BUDGET of its real-time
    budget (a loop held back uses all of it: what it would have needed is not seen).
    ``scheduling``: the node's (realtime.scheduling_state); a loop at normal priority
    (FIFO not permitted) draws on no budget, whatever its group holds."""
    scheduling = scheduling or {}
    budget = scheduling.get("rt_budget_share")
    if scheduling.get("policy") != "SCHED_FIFO" or loop_share is None or budget is None:
        return None
    if loop_share <= NEAR_BUDGET * budget:
        return None
    return (
        f"{role}: its loop used {100 * loop_share:.0f} % of a core, nearly all of its "
        f"real-time budget ({100 * budget:.0f} % per period): a loop over it is held back "
        f"until the next period and its ticks start late (in Docker, "
        f"WAVEBED_RT_{role.upper()}_US gives it more; docs/guide/docker.md)"
    )
