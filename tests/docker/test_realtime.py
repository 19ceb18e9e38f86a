"""Real time in the containers (docs/decisions/0006-realtime-budgets.md): the nodes may raise their
priority and lock their memory, as the caller and not as root; the Rerun collector
runs at the lowest priority; the plain compose path works without docker/.env."""

from __future__ import annotations

import json
import os
import re
import shutil
import time
from pathlib import Path

import pytest

from tests.docker.helpers import DOCKER, compose_command, load_json, sh

pytestmark = [pytest.mark.docker, pytest.mark.slow]

NODES = ("robot", "controller", "netem")
RT_CGROUP = Path("/sys/fs/cgroup/cpu/docker/cpu.rt_runtime_us")  # cgroup v1, RT_GROUP_SCHED
CAP_IPC_LOCK, CAP_SYS_NICE = 14, 23
SCHED_IDLE = 5  # sched(7)
# what a node reports of its scheduling, and who it runs as, inside a container
PROBE = """
import json, os
from wavebed.split.realtime.scheduling import RealtimeOptions, apply_scheduling
status = dict(l.split(':', 1) for l in open('/proc/self/status').read().splitlines())
print(json.dumps({**apply_scheduling(RealtimeOptions(), 'probe'), 'uid': os.getuid(),
                  'gid': os.getgid(), 'cap_eff': int(status['CapEff'], 16)}))
"""


def _services(env: dict[str, str]) -> dict[str, str]:
    """Each service's block of `compose config` (YAML; read as text: no YAML parser
    among the dependencies), its lines unindented by four."""
    lines = sh(*compose_command(), "config", env=env).stdout.splitlines()
    top = lines.index("services:")
    blocks: dict[str, list[str]] = {}
    for line in lines[top + 1 :]:
        if line and not line.startswith(" "):
            break
        if line.startswith("  ") and not line.startswith("   "):
            blocks[line.strip().rstrip(":")] = []
        elif blocks:
            blocks[list(blocks)[-1]].append(line[4:])
    return {name: "\n".join(body) + "\n" for name, body in blocks.items()}


def _caller() -> tuple[int, int]:
    """Who the containers should run as: this user, or 54321 when we are root
    (root would hide a container that forgot to drop its privileges)."""
    return (54321, 54321) if os.getuid() == 0 else (os.getuid(), os.getgid())


def test_the_compose_nodes_ask_for_real_time_and_the_collector_for_the_least_cpu(project):
    budgets = {"robot": 3500, "controller": 3400, "netem": 2500}  # each node its own
    env = {f"WAVEBED_RT_{role.upper()}_US": str(us) for role, us in budgets.items()}
    services = _services({**project.env(), **env})
    for role in NODES:
        node = services[role]
        assert "cap_add:\n- SYS_NICE\n- IPC_LOCK\n" in node, role
        assert "entrypoint:\n- as-caller\n- --rt\n- wavebed\n" in node, role
        assert f"cpu_rt_runtime: {budgets[role]}\n" in node, role
        assert "cpu_rt_period: 20000\n" in node, role
        assert "--rt-scope loop" in " ".join(node.split()), role  # only the loops draw on it
        assert "--spin 0" in " ".join(node.split()), role  # no budget spent spinning
        assert re.search(r"^user: '?\"?0:0", node, re.M), role  # as-caller drops it
    collector = services["rerun"]
    assert "entrypoint:\n- as-caller\n- rerun-collector\n" in collector
    assert "cpu_shares: 2\n" in collector and "cap_add" not in collector


def test_the_budget_shares_what_no_container_holds_5_4_5_and_fills_dockers_share(tmp_path):
    """docker/rt-budget.sh on a cgroup tree of plain files: the root group allows
    950 ms/s, Docker's group has 0 (so it gets 950 ms/s), a running container holds
    3 ms per 10 ms: 13000 µs per 20 ms are left, the robot and the proxy 5/14 of it
    (4642 µs), the controller 4/14 (3714 µs)."""
    root = tmp_path / "cpu"
    docker, other = root / "docker", root / "docker" / "abc123"
    other.mkdir(parents=True)
    (root / "cpu.rt_runtime_us").write_text("950000\n")
    (docker / "cpu.rt_runtime_us").write_text("0\n")
    (docker / "cpu.rt_period_us").write_text("1000000\n")
    (other / "cpu.rt_runtime_us").write_text("3000\n")
    (other / "cpu.rt_period_us").write_text("10000\n")
    env = {**os.environ, "DOCKER_CPU_CGROUP": str(docker), "WAVEBED_RT_PERIOD_US": "20000"}
    done = sh(str(DOCKER / "rt-budget.sh"), env=env)
    assert done.stdout.split() == ["4642", "3714", "4642"]
    assert (docker / "cpu.rt_runtime_us").read_text().strip() == "950000"
    (other / "cpu.rt_runtime_us").write_text("9000\n")  # nearly all taken: none left
    assert sh(str(DOCKER / "rt-budget.sh"), env=env).stdout.split() == ["0", "0", "0"]
    given = sh(str(DOCKER / "rt-budget.sh"), "5000", env=env)  # a proxy started by hand
    assert given.stdout.split() == ["5000", "4000", "5000"]  # the sides in proportion
    env["DOCKER_CPU_CGROUP"] = str(tmp_path / "nowhere")  # cgroup v2: nothing to ration
    assert sh(str(DOCKER / "rt-budget.sh"), env=env).stdout.split() == ["0", "0", "0"]


def test_fill_only_gives_dockers_cgroup_its_share_and_prints_nothing(tmp_path):
    """`rt-budget.sh --fill` (run.sh, for budgets of the user's own): Docker's
    group, at 0, gets what the root group allows less what another group holds."""
    root = tmp_path / "cpu"
    docker, elsewhere = root / "docker", root / "system.slice"
    docker.mkdir(parents=True)
    elsewhere.mkdir()
    (root / "cpu.rt_runtime_us").write_text("950000\n")
    (docker / "cpu.rt_runtime_us").write_text("0\n")
    (docker / "cpu.rt_period_us").write_text("1000000\n")
    (elsewhere / "cpu.rt_runtime_us").write_text("50000\n")
    env = {**os.environ, "DOCKER_CPU_CGROUP": str(docker)}
    done = sh(str(DOCKER / "rt-budget.sh"), "--fill", env=env)
    assert done.stdout == ""
    assert (docker / "cpu.rt_runtime_us").read_text().strip() == "900000"
    env["DOCKER_CPU_CGROUP"] = str(tmp_path / "nowhere")  # nothing rationed: nothing to do
    assert sh(str(DOCKER / "rt-budget.sh"), "--fill", env=env).stdout == ""


def test_run_sh_refuses_an_incomplete_set_of_node_budgets_before_anything_starts(project):
    project.variables |= {"WAVEBED_RT_ROBOT_US": "6000", "WAVEBED_RT_NETEM_US": "x"}
    done = project.run(timeout=60)
    assert done.returncode == 2
    want = "run: WAVEBED_RT_CONTROLLER_US: give all three node budgets, in µs (0: none)"
    assert done.stderr.strip().splitlines()[-1] == want
    label = f"label=com.docker.compose.project={project.name}"
    assert sh("docker", "ps", "-aq", "--filter", label).stdout.strip() == ""


@pytest.mark.skipif(not RT_CGROUP.exists(), reason="the kernel does not ration FIFO by cgroup")
def test_run_sh_gives_each_node_the_budget_the_user_names(project):
    """All three WAVEBED_RT_*_US given: the containers run with exactly those
    (read off the running containers) and say SCHED_FIFO."""
    budgets = {"robot": 6100, "controller": 5300, "netem": 6200}
    project.variables |= {f"WAVEBED_RT_{r.upper()}_US": str(us) for r, us in budgets.items()}
    project.variables |= {"RERUN": "off", "WAVEBED_ARGS": "--set t_end=4"}
    proc = project.start_run()
    seen: dict[str, int] = {}
    deadline = time.monotonic() + 120
    while len(seen) < 3 and time.monotonic() < deadline and proc.poll() is None:
        for role in NODES:
            ids = project.compose("ps", "-q", role, check=False).stdout.split()
            if ids and role not in seen:
                inspect = sh("docker", "inspect", "-f", "{{.HostConfig.CpuRealtimeRuntime}}", *ids)
                seen[role] = int(inspect.stdout.split()[0])
        time.sleep(0.2)
    output, _ = proc.communicate(timeout=180)
    assert proc.returncode == 0, output[-3000:]
    assert seen == budgets
    want = "real-time budget per 20000 µs, yours: robot 6100, controller 5300, netem 6200 µs"
    assert want in output
    for role in NODES:
        scheduling = load_json(project.out / f"{role}.json")["scheduling"]
        assert scheduling["policy"] == "SCHED_FIFO"
        # the node reads its budget from inside its container (wavebed/split/realtime/budget.py)
        assert scheduling["rt_budget_share"] == budgets[role] / 20_000


@pytest.mark.skipif(not RT_CGROUP.exists(), reason="the kernel does not ration FIFO by cgroup")
def test_a_robot_whose_loop_outgrows_its_budget_says_so_with_both_figures(project):
    """1200 µs per 20 ms (6 % of a core) is less than the robot's loop needs on this
    machine class (10-30 %): it is held back, and says what it used of which budget."""
    budgets = {"robot": 1200, "controller": 5300, "netem": 6200}
    project.variables |= {f"WAVEBED_RT_{r.upper()}_US": str(us) for r, us in budgets.items()}
    project.variables |= {"RERUN": "off", "WAVEBED_ARGS": "--set t_end=3"}
    done = project.run(timeout=240)
    output = done.stdout + done.stderr
    assert done.returncode == 0, output[-3000:]
    timing = load_json(project.out / "robot.json")["timing"]
    assert timing["loop_cpu_share"] > 0.9 * 0.06, timing
    line = re.search(
        r"robot: its loop used (\d+) % of a core, nearly all of its real-time budget "
        r"\(6 % per period\)",
        output,
    )
    assert line is not None, output[-3000:]
    assert int(line.group(1)) == round(100 * timing["loop_cpu_share"])
    assert timing["deadline_misses"] > 0  # held back: its ticks started late
    assert "controller: its loop used" not in output  # 26 % of a core is ample for it


def test_a_node_container_gets_fifo_and_locked_memory_as_the_caller(image):
    """as-caller drops root at once, keeping only CAP_SYS_NICE and CAP_IPC_LOCK:
    the node's own fallback line must not appear, and it must not be root."""
    uid, gid = _caller()
    cmd = ["docker", "run", "--rm", "--user", "0:0", "--cap-add", "SYS_NICE"]
    cmd += ["--cap-add", "IPC_LOCK", "-e", f"WAVEBED_UID={uid}", "-e", f"WAVEBED_GID={gid}"]
    if RT_CGROUP.exists():  # SCHED_FIFO needs a real-time budget in the container's cgroup
        budget = min(map(int, sh(str(DOCKER / "rt-budget.sh")).stdout.split()))
        if budget == 0:
            pytest.skip("no real-time budget left for a container (docker/rt-budget.sh)")
        cmd += ["--cpu-rt-period", "10000", "--cpu-rt-runtime", str(min(budget, 1000))]
    done = sh(*cmd, "--entrypoint", "as-caller", image, "--rt", "python3", "-c", PROBE)
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["not_permitted"] == [], done.stdout
    assert report["policy"] == "SCHED_FIFO" and report["priority"] == 20
    assert report["memory_locked_kib"] > 10_000
    assert (report["uid"], report["gid"]) == (uid, gid)
    assert report["cap_eff"] == 1 << CAP_SYS_NICE | 1 << CAP_IPC_LOCK


def test_without_the_capabilities_a_node_runs_on_at_normal_priority_as_the_caller(image):
    uid, gid = _caller()
    cmd = ["docker", "run", "--rm", "--user", "0:0", "--cap-drop", "SYS_NICE"]
    cmd += ["-e", f"WAVEBED_UID={uid}", "-e", f"WAVEBED_GID={gid}"]
    done = sh(*cmd, "--entrypoint", "as-caller", image, "--rt", "python3", "-c", PROBE)
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["policy"] == "SCHED_OTHER" and report["not_permitted"]
    assert "probe: real-time scheduling: not permitted" in done.stdout
    assert (report["uid"], report["gid"], report["cap_eff"]) == (uid, gid, 0)


def test_the_rerun_collector_runs_at_sched_idle_as_the_caller(project):
    uid, gid = _caller()
    project.variables |= {"WAVEBED_UID": str(uid), "WAVEBED_GID": str(gid)}
    # its file in the run's folder, the one the caller owns (results/<scenario>/ is root's)
    project.variables["RERUN_FILE"] = f"{project.run_folder}/run.rrd"
    os.chown(project.out, uid, gid)
    project.compose("up", "--detach", "--no-build", "rerun")
    container = project.compose("ps", "-q", "rerun").stdout.strip()
    server, top = _rerun_server(container)
    # the server is the script's own child ($!), so its SIGTERM reaches the server (the
    # script's other copy is its watch of the nodes, a subshell)
    parent = int(Path(f"/proc/{server}/status").read_text().split("PPid:")[1].split()[0])
    assert "/usr/local/bin/rerun-collector" in Path(f"/proc/{parent}/cmdline").read_text(), top
    stat = Path(f"/proc/{server}/stat").read_text().rsplit(")", 1)[1].split()
    assert int(stat[38]) == SCHED_IDLE  # field 41 of proc(5), "policy"
    status = Path(f"/proc/{server}/status").read_text()
    assert f"Uid:\t{uid}\t" in status and "CapEff:\t0000000000000000" in status


def _rerun_server(container: str, tries: int = 40) -> tuple[int, list[str]]:
    """The host pid of the collector's `rerun --save` process, and `docker top`."""
    for _ in range(tries):
        top = sh("docker", "top", container, "-eo", "pid,args").stdout.splitlines()[1:]
        for line in top:
            pid, args = line.split(None, 1)
            if args.split()[0].endswith("/rerun") and "--save" in args:
                return int(pid), top
        time.sleep(0.25)
    raise AssertionError(f"no rerun --save process in {container}: {top}")


@pytest.mark.slow
def test_plain_compose_up_works_without_docker_env_as_the_owner_of_the_secrets(project, tmp_path):
    """With SECRETS_DIR set and no WAVEBED_UID/GID (no docker/.env),
    the nodes used to run as uid 1000 and crash on their secrets (mode 700)."""
    uid, gid = _caller()
    secrets = tmp_path / "secrets-of-caller"
    shutil.copytree(project.secrets, secrets)
    for path in (secrets, *secrets.rglob("*"), project.results, project.out):
        os.chown(path, uid, gid)
    env = {k: v for k, v in project.env().items() if k not in ("WAVEBED_UID", "WAVEBED_GID")}
    env |= {"SECRETS_DIR": str(secrets), "MODE": "virtual", "WAVEBED_ARGS": "--set t_end=2"}
    env |= {"RERUN": "off"}
    no_env = tmp_path / "empty.env"
    no_env.write_text("")
    compose = [*compose_command(), "--env-file", str(no_env)]  # whatever docker/.env says
    sh(*compose, "up", "--detach", "--no-build", env=env)
    ids = [sh(*compose, "ps", "-q", r, env=env).stdout.strip() for r in NODES]
    codes = sh("docker", "wait", *ids, timeout=180).stdout.split()
    logs = "\n".join(sh("docker", "logs", i, check=False).stderr for i in ids)
    assert codes == ["0", "0", "0"], logs[-3000:]
    summary = project.out / "summary.json"
    assert load_json(summary)["ended_by"] == "finished"
    assert (summary.stat().st_uid, summary.stat().st_gid) == (uid, gid)
