"""wavebed.api: loading by name with Python overrides, runs, the result object."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

import wavebed
from tests.conftest import SCENARIOS
from wavebed import api
from wavebed.cli.commands import main
from wavebed.core.scenario_load import load_scenario, scenario_from_dict
from wavebed.core.schema import ScenarioError


def test_a_shipped_scenario_loads_by_name_as_by_path():
    assert wavebed.load("paper_fig9") == load_scenario(SCENARIOS / "paper_fig9.toml")


def test_python_overrides_mean_what_the_same_set_options_mean():
    python = api.load("paper_fig9", {"t_end": 2, "controller.K2": np.array([0.2, 0.3, 0.3])})
    sets = load_scenario(SCENARIOS / "paper_fig9.toml", ["t_end=2", "controller.K2=[0.2,0.3,0.3]"])
    assert python == sets


def test_an_unknown_name_lists_the_shipped_scenarios():
    with pytest.raises(ScenarioError, match=r"paper_fig99: no such scenario file .*paper_fig9"):
        api.load("paper_fig99")


def test_a_bad_override_is_the_one_line_of_the_command():
    with pytest.raises(ScenarioError, match=r"^robot.damping: expected a number, got string 'x'$"):
        api.load("paper_fig9", {"robot.damping": "x"})


def test_a_scenario_written_as_toml_loads_back_equal(tmp_path):
    scenario = api.load("lossy_fig8", {"robot.torque_limit": float("inf")})
    text = api.to_toml(scenario.to_dict())
    tomllib.loads(text)
    (tmp_path / "s.toml").write_text(text)
    assert load_scenario(tmp_path / "s.toml") == scenario


def test_a_run_gives_the_summary_signals_check_figure_and_arrow(tmp_path):
    result = wavebed.run("paper_fig6", {"t_end": 1.0})
    assert result.status == result.summary["status"] and result.out is None
    q = result.signals["q"]
    assert q.shape == (1000, 3) and result.signals["t"][-1] == pytest.approx(0.999)
    assert result.check()["guarantees"][0]["claim"].startswith("Thm 1")
    json.dumps(result.summary)  # plain data, as summary.json
    fig = result.figure()
    assert len(fig.axes) == 2
    table = result.to_arrow()
    assert table.num_rows == 1000 and table.schema.metadata[b"scenario"] == b"paper_fig6"
    np.testing.assert_array_equal(table["q/yaw"].to_numpy(), q[:, 0])
    import pyarrow.parquet as pq

    back = pq.read_table(result.to_parquet(tmp_path / "run.parquet"))
    np.testing.assert_array_equal(back["tau_s/elbow"].to_numpy(), result.signals["tau_s"][:, 2])
    assert result.save_figure(tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("written", [True, False], ids=["with_out", "in_memory"])
def test_api_parquet_is_the_export_command_of_the_same_run(tmp_path, written):
    import pyarrow.parquet as pq

    folder = tmp_path / "run"
    result = wavebed.run("tracking_sine", {"t_end": 1.0}, out=folder, figure=False)
    assert main(["export", str(folder), "--format", "parquet"]) == 0
    exported = pq.read_table(folder / "signals.parquet")
    if not written:
        result = wavebed.run("tracking_sine", {"t_end": 1.0})
    mine = pq.read_table(result.to_parquet(tmp_path / "api.parquet"))
    assert mine.column_names == exported.column_names
    assert "q/yaw" in mine.column_names and "T1_release_tick/0" in mine.column_names
    assert mine.schema.equals(exported.schema, check_metadata=True)  # types, units, ...
    for name in mine.column_names:  # the same bits (NaN where no sample was used yet)
        assert mine[name].to_numpy().tobytes() == exported[name].to_numpy().tobytes(), name
    assert mine.schema.metadata == exported.schema.metadata
    assert [f.metadata for f in mine.schema] == [f.metadata for f in exported.schema]
    assert json.loads(mine.schema.metadata[b"joint_names"]) == ["yaw", "shoulder", "elbow"]
    assert mine.schema.field("qd/shoulder").metadata[b"unit"] == b"rad"
    assert b"wavebed_version" in mine.schema.metadata[b"provenance"]


def test_a_two_column_signal_is_not_labelled_by_joint_names_on_a_two_joint_robot():
    lock = ["panda_joint3", "panda_joint4", "panda_joint5", "panda_joint6", "panda_joint7"]
    lock += ["panda_finger_joint1", "panda_finger_joint2"]
    overrides = {"robot.urdf": "panda", "robot.lock_joints": lock, "t_end": 1.0}
    result = wavebed.run("paper_fig6", overrides, figure=False)
    names = result.to_arrow().column_names
    assert result.signals["T1_release_tick"].shape[1] == 2  # as wide as the robot
    assert "T1_release_tick/0" in names and "T1_release_tick/panda_joint1" not in names
    assert "q/panda_joint1" in names and "q/panda_joint2" in names


def test_the_sim_command_writes_what_the_api_returns(tmp_path, capsys):
    assert main(["sim", "paper_fig6", "--set", "t_end=1", "--out", str(tmp_path), "--quiet"]) == 0
    result = api.run("paper_fig6", {"t_end": 1.0})
    with np.load(tmp_path / "signals.npz") as data:
        assert data["q"].tobytes() == result.signals["q"].tobytes()
        assert sorted(data.files) == sorted(result.signals)
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["final_error"] == result.summary["final_error"]


def test_the_check_command_prints_the_api_text(capsys):
    assert main(["check", str(SCENARIOS / "paper_fig7.toml")]) == 0
    assert capsys.readouterr().out.strip() == api.check(api.load("paper_fig7"))["text"]


def test_check_notes_say_the_theorems_cover_set_points_only():
    notes = api.check(api.load("tracking_sine"))["notes"]
    assert notes and "cover set points only" in notes[0]
    assert api.check(api.load("paper_fig6"))["notes"] == []


def test_a_loaded_scenario_takes_no_overrides_and_modes_are_named():
    scenario = scenario_from_dict({"controller": {"qd": [0.1, 0.2, 0.3]}, "t_end": 0.01})
    with pytest.raises(ValueError, match="overrides go with a scenario name"):
        api.run(scenario, {"t_end": 1.0})
    with pytest.raises(ValueError, match="mode must be one of"):
        api.run(scenario, mode="docker")


def test_a_reference_is_a_signal_in_the_figure_and_the_rerun_columns():
    from wavebed.recording.columns import controller_columns

    result = api.run("tracking_sine", {"t_end": 6.0})
    qd = result.signals["qd"]
    assert qd[0, 0] == 0.4 and qd[-1, 0] != 0.4  # q_d(t) starts to move at reference.start = 5 s
    cols = controller_columns(result.signals, result.resolved)
    np.testing.assert_array_equal(cols["/controller/joint/0/qd"], qd[:, 0])
    dashed = [line for line in result.figure().axes[0].lines if line.get_linestyle() == "--"]
    np.testing.assert_array_equal(dashed[0].get_ydata(), qd[:, 0])


def test_a_shipped_scenario_is_found_by_name_from_another_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["check", "paper_fig9"]) == 0
    assert capsys.readouterr().out.startswith("paper_fig9: architecture position_feedback")


@pytest.mark.slow
def test_a_split_run_without_out_leaves_no_temporary_folder(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where mkdtemp and co. write
    split = api.run("paper_fig6", {"t_end": 1.0}, mode="split")
    assert split.exit_code == 0 and split.out is None
    assert split.signals["q"].shape == (1000, 3)  # read before the folder went
    assert list(tmp_path.iterdir()) == []
    sim = api.run("paper_fig6", {"t_end": 1.0})
    assert split.signals["q"].tobytes() == sim.signals["q"].tobytes()


@pytest.mark.slow
def test_a_reference_runs_bit_for_bit_alike_in_split_virtual_time(tmp_path):
    scenario = api.load("tracking_sine", {"t_end": 5.5})
    sim = api.run(scenario)
    split = api.run(scenario, mode="split", out=tmp_path / "split")
    assert split.exit_code == 0
    for name in ("q", "qdot", "tau_s", "qd"):
        assert split.signals[name].tobytes() == sim.signals[name].tobytes(), name
