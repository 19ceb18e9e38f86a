"""A node's real-time budget read from its cgroup, and the line it says when its
loop needed most of it (wavebed/split/realtime/budget.py,
docs/decisions/0006-realtime-budgets.md). The cgroup files are written in tmp_path as the
kernel lays them out (cgroup v1); the container's own view is tested with Docker in
tests/docker/test_realtime.py."""

from __future__ import annotations

from pathlib import Path

from wavebed.split.realtime.budget import budget_warning, rt_budget_share
from wavebed.split.realtime.scheduling import scheduling_state


def _group(folder: Path, runtime: int, period: int) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "cpu.rt_runtime_us").write_text(f"{runtime}\n")
    (folder / "cpu.rt_period_us").write_text(f"{period}\n")


def _proc(tmp_path: Path, cpu_line: str) -> Path:
    proc = tmp_path / "cgroup"
    proc.write_text(f"12:pids:/x\n{cpu_line}\n3:cpuset:/x\n")
    return proc


def test_a_host_process_reads_its_own_group_under_the_mount(tmp_path):
    root = tmp_path / "fs"
    _group(root / "cpu,cpuacct", 950_000, 1_000_000)  # the root group: the system's 95 %
    _group(root / "cpu,cpuacct/user.slice", 0, 1_000_000)
    proc = _proc(tmp_path, "4:cpu,cpuacct:/user.slice")
    assert rt_budget_share(proc, root) == 0.0  # a group with no FIFO time


def test_a_container_reads_the_group_mounted_at_the_root_of_its_namespace(tmp_path):
    root = tmp_path / "fs"
    _group(root / "cpu", 6100, 20_000)  # docker: cpu_rt_runtime 6100us, period 20000us
    proc = _proc(tmp_path, "1:cpu:/docker/542c8981cedc")  # that path is not mounted inside
    assert rt_budget_share(proc, root) == 6100 / 20_000


def test_no_budget_where_the_kernel_does_not_ration_fifo_time(tmp_path):
    root = tmp_path / "fs"
    assert rt_budget_share(_proc(tmp_path, "0::/user.slice"), root) is None  # cgroup v2
    _group(root / "cpu", -1, 1_000_000)  # an unlimited runtime
    assert rt_budget_share(_proc(tmp_path, "1:cpu:/"), root) is None
    assert rt_budget_share(tmp_path / "missing", root) is None


def test_this_machine_reports_what_its_cgroup_holds():
    share = scheduling_state()["rt_budget_share"]
    assert share is None or 0.0 <= share <= 1.0


def test_a_loop_over_nine_tenths_of_its_budget_is_named_with_both_figures():
    fifo = {"policy": "SCHED_FIFO", "rt_budget_share": 0.34}
    assert budget_warning("robot", 0.30, fifo) is None  # 88 % of it
    line = budget_warning("robot", 0.32, fifo)
    assert line is not None and line.startswith("robot: its loop used 32 % of a core")
    assert "real-time budget (34 % per period)" in line and "WAVEBED_RT_ROBOT_US" in line
    assert budget_warning("netem", None, fifo) is None  # not a real-time run
    no_budget = {"policy": "SCHED_FIFO", "rt_budget_share": None}
    assert budget_warning("netem", 0.9, no_budget) is None  # no budget to compare with


def test_a_loop_refused_fifo_draws_on_no_budget_and_is_not_named():
    """In a container without capabilities (or a group with no FIFO time) the node
    runs at normal priority: its group's 0 % budget does not hold it back."""
    normal = {"policy": "SCHED_OTHER", "rt_budget_share": 0.0}
    assert budget_warning("robot", 0.12, normal) is None
    assert budget_warning("robot", 0.12, None) is None
