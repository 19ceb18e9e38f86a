"""The image builds with no registry: a debootstrap base, wheels from the host."""

from __future__ import annotations

import json
import os
import time

import pytest

from tests.docker.helpers import DOCKER, sh

pytestmark = [pytest.mark.docker, pytest.mark.slow]


def _base_image() -> tuple[str, float]:
    began = time.monotonic()
    name = sh(str(DOCKER / "base-image.sh"), timeout=1800).stdout.strip()
    return name, time.monotonic() - began


def test_base_image_is_imported_from_debootstrap_and_reused_by_its_recipe_hash():
    name, _ = _base_image()
    again, seconds = _base_image()
    assert again == name and name.startswith("wavebed-base:")
    assert seconds < 10  # reused, not rebuilt
    info = json.loads(sh("docker", "image", "inspect", name).stdout)[0]
    assert info["RepoDigests"] == []  # never pulled from, nor pushed to, a registry
    history = sh("docker", "history", "--no-trunc", "--format", "{{.Comment}}", name).stdout
    assert "debootstrap --variant=minbase" in history  # made by docker import, not FROM
    # the tag is the hash of the recipe: a changed recipe makes another image
    digest = sh("sha256sum", str(DOCKER / "base-image.sh")).stdout[:12]
    assert name == f"wavebed-base:{digest}"


@pytest.mark.slow
def test_the_image_is_built_on_the_local_base_with_no_network_and_runs_every_role(image, build_log):
    base, _ = _base_image()
    base_id = json.loads(sh("docker", "image", "inspect", base).stdout)[0]["Id"]
    layers = json.loads(sh("docker", "image", "inspect", image).stdout)[0]["RootFS"]["Layers"]
    base_layers = json.loads(sh("docker", "image", "inspect", base).stdout)[0]["RootFS"]["Layers"]
    assert layers[: len(base_layers)] == base_layers, f"{image} is not built on {base} ({base_id})"
    assert f"docker build {image} (network: none)" in build_log["output"]
    assert json.loads(sh("docker", "image", "inspect", image).stdout)[0]["RepoDigests"] == []
    # every role's entry point works in the image, as any user
    user = ["--user", f"{os.getuid() + 1234}:{os.getgid() + 1234}"]
    for role in ("robot", "controller", "netem"):
        done = sh("docker", "run", "--rm", *user, image, role, "--help")
        assert "--zenoh-config" in done.stdout and "--rerun" in done.stdout
    sh("docker", "run", "--rm", "--entrypoint", "sh", image, "-c", "command -v rerun-collector")


def test_a_scenario_runs_in_the_image_as_any_user(image, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    done = sh(
        "docker", "run", "--rm", "--network", "none",
        "--user", f"{os.getuid()}:{os.getgid()}",
        "-v", f"{out}:/results", image,
        "sim", "scenarios/paper_fig6.toml", "--set", "t_end=1", "--out", "/results", "--quiet",
    )  # fmt: skip
    assert done.returncode == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 1000
    assert (out / "figure.png").stat().st_uid == os.getuid()
