"""Helpers for the Docker tests: the daemon check, compose runs, intruders."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCKER = ROOT / "docker"
COMPOSE_FILE = DOCKER / "compose.yaml"
INTRUDER = Path(__file__).with_name("intruder.py")


def docker_daemon() -> str | None:
    """None if a Docker daemon answers, else why not (the skip reason)."""
    if shutil.which("docker") is None:
        return "no `docker` command on this machine"
    try:
        done = subprocess.run(
            ["docker", "info", "--format", "{{.ServerVersion}}"],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"`docker info` failed: {err}"
    if done.returncode != 0:
        return f"`docker info` failed: {(done.stderr or done.stdout).strip()[:200]}"
    return None


def compose_command() -> list[str]:
    """`docker compose` if the plugin is there, else the old `docker-compose`."""
    plugin = subprocess.run(["docker", "compose", "version"], capture_output=True)
    base = ["docker", "compose"] if plugin.returncode == 0 else ["docker-compose"]
    return [*base, "-f", str(COMPOSE_FILE)]


def sh(*cmd: str, timeout: float = 120, check: bool = True, **kw) -> subprocess.CompletedProcess:
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)
    if check and done.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} -> {done.returncode}\n{done.stdout}\n{done.stderr}")
    return done


@dataclass
class Project:
    """One compose project of a test: its variables, run.sh, and its cleanup."""

    name: str
    results: Path
    secrets: Path
    image: str
    scenario: str = "paper_fig9"
    variables: dict[str, str] = field(default_factory=dict)
    extra_containers: list[str] = field(default_factory=list)
    extra_networks: list[str] = field(default_factory=list)

    run_folder: str = "run"  # run.sh's RUN_FOLDER (its default: <UTC time>-docker)

    @property
    def out(self) -> Path:
        """The run's result folder: results/<scenario>/<run folder>."""
        return self.results / self.scenario / self.run_folder

    def env(self) -> dict[str, str]:
        return {
            **os.environ,
            "COMPOSE_PROJECT_NAME": self.name,
            "RESULTS_DIR": str(self.results),
            "SECRETS_DIR": str(self.secrets),
            "WAVEBED_IMAGE": self.image,
            "SCENARIO": self.scenario,
            "RUN_FOLDER": self.run_folder,  # run.sh
            "WAVEBED_OUT": f"results/{self.scenario}/{self.run_folder}",  # plain compose
            "WAVEBED_UID": str(os.getuid()),
            "WAVEBED_GID": str(os.getgid()),
            **self.variables,
        }

    def compose(self, *args: str, timeout: float = 120, check: bool = True):
        return sh(*compose_command(), *args, timeout=timeout, check=check, env=self.env())

    def run(self, timeout: float = 240) -> subprocess.CompletedProcess:
        """docker/run.sh, to its end."""
        return sh(str(DOCKER / "run.sh"), timeout=timeout, check=False, env=self.env())

    def start_run(self) -> subprocess.Popen:
        """docker/run.sh in the background, in its own process group (like a terminal's)."""
        return subprocess.Popen(
            [str(DOCKER / "run.sh")],
            env=self.env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )

    def network(self, name: str) -> str:
        return f"{self.name}_{name}"

    def intruder(
        self, label: str, network: str, *args: str, mounts: dict[Path, str] | None = None
    ) -> str:
        """Start intruder.py in the wavebed image on ``network``; its container name."""
        container = f"{self.name}_intruder_{label}"
        volumes = [f"{INTRUDER}:/intruder.py:ro", f"{self.out}:/results:ro"]
        volumes += [f"{host}:{inside}:ro" for host, inside in (mounts or {}).items()]
        cmd = ["docker", "run", "-d", "--name", container, "--network", network]
        cmd += ["--user", f"{os.getuid()}:{os.getgid()}"]
        for volume in volumes:
            cmd += ["-v", volume]
        cmd += ["--entrypoint", "python3", self.image, "/intruder.py", "--run", self.scenario]
        cmd += ["--until", "/results/summary.json", *args]
        sh(*cmd)
        self.extra_containers.append(container)
        return container

    def cleanup(self) -> None:
        for container in self.extra_containers:
            sh("docker", "rm", "-f", container, check=False)
        self.compose("down", "--remove-orphans", "--timeout", "5", check=False)
        for network in self.extra_networks:
            sh("docker", "network", "rm", network, check=False)


def intruder_report(container: str, timeout: float = 120) -> dict:
    """Wait for an intruder to end; its JSON report (the last line of its output)."""
    sh("docker", "wait", container, timeout=timeout)
    logs = sh("docker", "logs", container).stdout.strip().splitlines()
    assert logs, f"{container} printed nothing"
    return json.loads(logs[-1])


def wait_for_log(container: str, text: str, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        done = sh("docker", "logs", container, check=False)
        if text in done.stdout + done.stderr:
            return
        time.sleep(0.25)
    raise AssertionError(f"{container} never said {text!r}")


def load_json(path: Path) -> dict:
    return json.loads(path.read_text())
