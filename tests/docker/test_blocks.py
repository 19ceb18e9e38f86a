"""A block of one's own ("package.module:Class") runs unchanged in Docker with
its code mounted: `BLOCKS_DIR=... docker/run.sh` (docker/compose.blocks.yaml).

Virtual time (MODE=virtual), so the containers' run must equal the host's
`wavebed sim` of the same scenario bit for bit.
"""

from __future__ import annotations

import pytest

from tests.docker.helpers import load_json, sh
from tests.split.helpers import ROOT, load_signals, sim

pytestmark = [pytest.mark.docker, pytest.mark.slow]

BLOCK = "examples.pd_wave:PDWaveController"
NAME = "pd_wave_docker"


def _scenario_dir(tmp_path):
    """paper_fig6 for 2 s with the example controller, in a SCENARIOS_DIR of its own."""
    text = (ROOT / "scenarios" / "paper_fig6.toml").read_text()
    text = text.replace('name = "paper_fig6"', f'name = "{NAME}"')
    text = text.replace("t_end = 40.0", "t_end = 2.0")
    text = text.replace("[controller]\n", f'[controller]\nblock = "{BLOCK}"\n')
    assert BLOCK in text and "t_end = 2.0" in text  # the shipped file still reads so
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / f"{NAME}.toml").write_text(text)
    return folder


def _use(project, tmp_path) -> None:
    project.scenario = NAME
    project.out.mkdir(parents=True, exist_ok=True)
    project.variables |= {
        "SCENARIOS_DIR": str(_scenario_dir(tmp_path)),
        "MODE": "virtual",
        "RERUN": "off",
    }


@pytest.mark.slow
def test_a_mounted_block_runs_in_docker_bit_for_bit_like_the_host_sim(project, tmp_path):
    _use(project, tmp_path)
    project.variables["BLOCKS_DIR"] = str(ROOT / "examples")
    done = project.run(timeout=300)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    summary = load_json(project.out / "summary.json")
    assert summary["ended_by"] == "finished" and summary["steps"] == 2000
    assert summary["scenario"] == NAME and summary["config"]["controller"]["block"] == BLOCK
    host = tmp_path / "host"
    want = sim(tmp_path / "scenarios" / f"{NAME}.toml", host, [])
    got = load_signals(project.out)
    for name in ("q", "qdot", "tau_s", "yc", "xc"):
        assert got[name].tobytes() == want[name].tobytes(), name
    assert summary["status"] == load_json(host / "summary.json")["status"]


@pytest.mark.slow
def test_a_block_that_is_not_mounted_fails_with_one_line_and_a_nonzero_exit(project, tmp_path):
    _use(project, tmp_path)  # no BLOCKS_DIR: the image has no `examples`
    done = project.run(timeout=300)
    assert done.returncode == 2, (done.stdout + done.stderr)[-3000:]
    assert "controller.block: cannot import 'examples.pd_wave'" in done.stdout + done.stderr
    assert not (project.out / "summary.json").exists()


def test_a_blocks_dir_that_does_not_exist_is_refused_before_anything_starts(project, tmp_path):
    _use(project, tmp_path)
    project.variables["BLOCKS_DIR"] = str(tmp_path / "nowhere")
    done = project.run(timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [f"run: BLOCKS_DIR: no folder {tmp_path}/nowhere"]
    assert (
        sh(
            "docker", "ps", "-q", "--filter", f"label=com.docker.compose.project={project.name}"
        ).stdout.strip()
        == ""
    )
