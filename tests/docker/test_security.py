"""Secure by default between containers: an intruder on neither network, or
on a node network without the credentials, cannot get frames to the robot;
one with a side's stolen credentials gets in, but the access control stops
its frames: only the proxy may put on the inputs.

The run is in virtual time so "the robot saw none" is exact: its packet count
equals that of a clean split run on the host, nothing is rejected, and its
trajectory equals the in-process one bit for bit. The intruders' well-formed
frames would be used at once (newest send tick, already released), and their
malformed ones would be counted as rejected, so any frame that got through
would show.
"""

from __future__ import annotations

import json
import os

import pytest

from tests.docker.helpers import intruder_report, load_json, sh, wait_for_log
from tests.split.helpers import ROOT, load_signals, run_cli, sim

pytestmark = [pytest.mark.docker, pytest.mark.slow]

T_END = "20"
SCENARIO = ROOT / "scenarios" / "paper_fig9.toml"


def _config(path, *, cert: str | None = None, user: str | None = None, password: str = ""):
    """An intruder's Zenoh config: TLS with our CA, maybe a certificate and a password."""
    tls = {"root_ca_certificate": "/intr/ca.pem"}
    if cert:
        tls |= {
            "enable_mtls": True,
            "connect_private_key": f"/intr/{cert}/key.pem",
            "connect_certificate": f"/intr/{cert}/cert.pem",
        }
    transport: dict = {"link": {"tls": tls}}
    if user:
        transport["auth"] = {"usrpwd": {"user": user, "password": password}}
    path.write_text(json.dumps({"transport": transport}))
    path.chmod(0o600)
    return path


def _kit(secrets, tmp_path):
    """The intruders' files: the public CA, two stolen certificates, their configs."""
    kit = tmp_path / "kit"
    kit.mkdir()
    (kit / "ca.pem").write_bytes((secrets / "public" / "ca.pem").read_bytes())
    for role in ("robot", "controller"):
        (kit / role).mkdir()
        for name in ("cert.pem", "key.pem"):
            (kit / role / name).write_bytes((secrets / role / name).read_bytes())
    users = dict(
        line.split(":", 1) for line in (secrets / "netem" / "users.txt").read_text().splitlines()
    )
    _config(kit / "ca_only.json5")
    _config(kit / "no_password.json5", cert="robot")
    _config(kit / "wrong_password.json5", cert="robot", user="robot", password="guess")
    _config(kit / "password_only.json5", user="robot", password=users["robot"])
    _config(
        kit / "stolen.json5", cert="controller", user="controller", password=users["controller"]
    )
    return kit


@pytest.mark.slow
def test_intruders_cannot_put_frames_on_the_robots_input(project, secrets, tmp_path):
    project.variables |= {"MODE": "virtual", "RERUN": "off", "WAVEBED_ARGS": f"--set t_end={T_END}"}
    kit = _kit(secrets, tmp_path)
    mounts = {kit: "/intr"}
    # the proxy first (it waits for the sides), so the intruders are in place before the run
    project.compose("up", "--detach", "--no-deps", "netem")
    netem = project.compose("ps", "-q", "netem").stdout.strip()
    addresses = json.loads(sh("docker", "inspect", netem).stdout)[0]["NetworkSettings"]["Networks"]
    ips = [net["IPAddress"] for net in addresses.values()]
    outside = f"{project.name}_outside"
    sh("docker", "network", "create", outside)
    project.extra_networks.append(outside)
    robot_net = project.network("robot_net")
    tls = ["--connect", "tls/netem:7447"]

    def intrude(label: str, network: str, config: str | None, *extra: str) -> str:
        args = [*tls, *extra] + (["--zenoh-config", f"/intr/{config}.json5"] if config else [])
        return project.intruder(label, network, *args, mounts=mounts)

    everywhere = [a for ip in ips for a in ("--connect", f"tls/{ip}:7447")]
    intruders = {
        # on neither network, with every credential: it cannot even reach the proxy
        "outsider": intrude("outsider", outside, "stolen", *everywhere),
        # on the robot's network, without (all) the credentials
        "plain": project.intruder("plain", robot_net, "--connect", "tcp/netem:7447"),
        "ca_only": intrude("ca_only", robot_net, "ca_only"),
        "no_password": intrude("no_password", robot_net, "no_password"),
        "wrong_password": intrude("wrong_password", robot_net, "wrong_password"),
        "password_only": intrude("password_only", robot_net, "password_only"),
        # with the controller's certificate and password: it gets in (client or peer)
        "stolen": intrude("stolen", robot_net, "stolen"),
        "stolen_peer": intrude("stolen_peer", robot_net, "stolen", "--mode", "peer"),
    }
    wait_for_log(intruders["stolen"], "intruder: connected")
    done = project.run()
    assert done.returncode == 0, done.stdout[-3000:]
    reports = {label: intruder_report(container) for label, container in intruders.items()}

    for label in ("outsider", "plain", "ca_only", "no_password", "wrong_password", "password_only"):
        assert reports[label]["peers"] == [], (label, reports[label])
        assert reports[label]["published"] == 0 < reports[label]["attempts"], label
    for label in ("stolen", "stolen_peer"):
        assert reports[label]["peers"] and reports[label]["published"] > 100, reports[label]

    # what the sides saw: exactly a clean run's packets, none rejected
    clean = tmp_path / "clean"
    overrides = ["--set", f"t_end={T_END}"]
    ran = run_cli("run", str(SCENARIO), "--out", str(clean), "--quiet", *overrides, timeout=300)
    assert ran.returncode == 0, ran.stderr
    for role in ("robot", "controller"):
        got, want = load_json(project.out / f"{role}.json"), load_json(clean / f"{role}.json")
        assert set(got["packets_rejected"].values()) == {0}, (role, got["packets_rejected"])
        assert got["packets_received"] == want["packets_received"], role
        assert got["stale_dropped"] == want["stale_dropped"], role
    expected = sim(SCENARIO, tmp_path / "sim", overrides)
    assert load_signals(project.out)["q"].tobytes() == expected["q"].tobytes()
    assert os.path.exists(project.out / "summary.json")
