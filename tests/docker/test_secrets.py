"""The secrets of a secure compose run: made locally, never committed, valid
Zenoh 1.10 configs (TLS, user/password, access control). No Docker needed."""

from __future__ import annotations

import os
import shutil
import stat
import subprocess

import pytest
import zenoh

from tests.docker.helpers import DOCKER, ROOT

ROLES = ("netem", "robot", "controller")


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    if shutil.which("openssl") is None:
        pytest.fail("make-secrets.sh needs openssl, which this machine lacks")
    path = tmp_path_factory.mktemp("secrets") / "s"
    env = {**os.environ, "SECRETS_DIR": str(path)}
    subprocess.run([str(DOCKER / "make-secrets.sh")], env=env, check=True, capture_output=True)
    return path


def test_every_node_gets_only_its_own_secrets_readable_by_its_owner_only(made):
    assert sorted(p.name for p in (made / "netem").iterdir()) == [
        "ca.pem", "cert.pem", "key.pem", "run.key", "users.txt", "zenoh.json5",
    ]  # fmt: skip
    for role in ("robot", "controller"):
        assert sorted(p.name for p in (made / role).iterdir()) == [
            "ca.pem", "cert.pem", "key.pem", "run.key", "zenoh.json5",
        ]  # fmt: skip
    for role in ROLES:
        for path in (made / role).iterdir():
            assert stat.S_IMODE(path.stat().st_mode) == 0o600, path
    assert not any((made / "public").glob("*.key"))
    assert not list(made.rglob("ca.key")), "the CA key is thrown away once it has signed"


def test_the_three_nodes_share_one_random_run_key_that_wavebed_accepts(made):
    from wavebed.split.protocol.keyfile import load_key

    keys = {role: load_key(made / role / "run.key") for role in ROLES}
    assert len(set(keys.values())) == 1 and len(keys["netem"]) == 32
    again = made.parent / "again-key"
    env = {**os.environ, "SECRETS_DIR": str(again)}
    subprocess.run([str(DOCKER / "make-secrets.sh")], env=env, check=True, capture_output=True)
    assert load_key(again / "netem" / "run.key") != keys["netem"]
    # secrets made before the run key existed get one, and keep the rest
    for role in ROLES:
        (again / role / "run.key").unlink()
    users = (again / "netem" / "users.txt").read_text()
    subprocess.run([str(DOCKER / "make-secrets.sh")], env=env, check=True, capture_output=True)
    assert (again / "netem" / "users.txt").read_text() == users
    assert len({load_key(again / role / "run.key") for role in ROLES}) == 1


def test_passwords_are_random_and_the_proxy_knows_both(made):
    users = dict(
        line.split(":", 1) for line in (made / "netem" / "users.txt").read_text().splitlines()
    )
    assert set(users) == {"robot", "controller"}
    assert users["robot"] != users["controller"] and len(users["robot"]) >= 32
    for role in ("robot", "controller"):
        assert f'password: "{users[role]}"' in (made / role / "zenoh.json5").read_text()
    again = made.parent / "again"
    env = {**os.environ, "SECRETS_DIR": str(again)}
    subprocess.run([str(DOCKER / "make-secrets.sh")], env=env, check=True, capture_output=True)
    assert (again / "netem" / "users.txt").read_text() != (made / "netem" / "users.txt").read_text()


def test_certificates_name_the_nodes_and_chain_to_the_local_ca(made):
    for role, usage in (
        ("netem", "serverAuth"),
        ("robot", "clientAuth"),
        ("controller", "clientAuth"),
    ):
        cert = made / role / "cert.pem"
        text = subprocess.run(
            ["openssl", "x509", "-in", str(cert), "-noout", "-subject", "-ext", "subjectAltName"],
            capture_output=True, text=True, check=True,
        ).stdout  # fmt: skip
        assert f"CN = {role}" in text and f"DNS:{role}" in text
        verify = subprocess.run(
            ["openssl", "verify", "-CAfile", str(made / "public" / "ca.pem"),
             "-purpose", "sslserver" if usage == "serverAuth" else "sslclient", str(cert)],
            capture_output=True, text=True,
        )  # fmt: skip
        assert verify.returncode == 0, verify.stdout + verify.stderr


@pytest.mark.parametrize("role", ROLES)
def test_each_config_is_valid_for_zenoh_and_secures_the_link(made, role):
    config = zenoh.Config.from_file(str(made / role / "zenoh.json5"))  # rejects unknown keys
    tls = config.get_json("transport/link/tls")
    assert '"enable_mtls":true' in tls and "/secrets/ca.pem" in tls
    acl = config.get_json("access_control")
    assert '"enabled":true' in acl and '"default_permission":"deny"' in acl
    usrpwd = config.get_json("transport/auth/usrpwd")
    if role == "netem":
        assert "/secrets/users.txt" in usrpwd
    else:
        assert f'"user":"{role}"' in usrpwd
    # our endpoint settings still apply: the file leaves them alone
    from wavebed.transport.zenoh_transport import zenoh_config

    merged = zenoh_config(["tls/0.0.0.0:7447"], [], made / role / "zenoh.json5")
    assert merged.get_json("listen/endpoints") == '["tls/0.0.0.0:7447"]'
    assert merged.get_json("mode") == '"peer"'


def test_only_the_proxy_may_put_on_the_inputs(made):
    """The ACL: a side accepts puts on its inbox from CN=netem only; the proxy
    accepts puts only on the sender's own outbox."""
    netem = (made / "netem" / "zenoh.json5").read_text()
    for role in ("robot", "controller"):
        side = (made / role / "zenoh.json5").read_text()
        assert 'cert_common_names: ["netem"]' in side
        assert f'key_exprs: ["wavebed/*/{role}/in"]' in side
        assert f'{{ id: "{role}", cert_common_names: ["{role}"], usernames: ["{role}"] }}' in netem
    ingress_puts = [
        line for line in netem.splitlines() if 'messages: ["put"], flows: ["ingress"]' in line
    ]
    assert len(ingress_puts) == 2  # the two outboxes, nothing else comes in


def test_wheels_rootfs_and_secrets_are_never_committed():
    for path in ("docker/wheels/x.whl", "docker/rootfs/x", "docker/secrets/robot/key.pem"):
        done = subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT)
        assert done.returncode == 0, f"{path} is not gitignored"
