"""Scenario loading: typed frozen config, overrides, path resolution, one-line errors."""

from __future__ import annotations

import dataclasses
import math

import pytest

from wavebed.core.scenario_load import load_scenario, scenario_from_dict
from wavebed.core.schema import ScenarioError, parse_override, set_path

MINIMAL = {"controller": {"qd": [0.1, 0.2, 0.3]}}


def test_every_shipped_scenario_loads(scenarios_dir):
    names = sorted(p.stem for p in scenarios_dir.glob("*.toml"))
    assert names == [
        "lossy_fig8",
        "paper_direct",
        "paper_fig6",
        "paper_fig6_offset",
        "paper_fig7",
        "paper_fig8",
        "paper_fig9",
        "tracking_sine",
    ]
    for name in names:
        s = load_scenario(scenarios_dir / f"{name}.toml")
        assert s.name == name
        assert s.controller.qd == (0.4, 0.5, 0.3)  # Sec. V: qd = [0.4, 0.5, 0.3] rad


def test_paper_gains_are_in_si_units(scenarios_dir):
    # Sec. V, mN·m → N·m: K1 = 40, K2 = diag(400, 600, 600), b = 40 for Fig. 6
    s = load_scenario(scenarios_dir / "paper_fig6.toml")
    assert (s.controller.K1, s.controller.K2, s.controller.b) == (0.040, (0.4, 0.6, 0.6), 0.040)
    assert (s.delay.T1.value, s.delay.T2.value) == (0.3, 0.2)  # Sec. V: T1 = 0.3 s, T2 = 0.2 s


def test_scenario_is_frozen():
    s = scenario_from_dict(MINIMAL)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.t_end = 1.0  # type: ignore[misc]


def test_overrides_are_toml_values_and_bare_strings(scenarios_dir):
    s = load_scenario(
        scenarios_dir / "paper_fig6.toml",
        [
            "t_end=2",
            "robot.damping=0.1",
            "robot.q0=[0, 0.1, 0]",
            "controller.K2=0.3",
            "delay.T1.kind=paper38",
            "robot.gravity_compensation=paper36",  # bare string, no quotes
            "name='renamed'",
        ],
    )
    assert (s.t_end, s.steps) == (2.0, 2000)
    assert s.robot.damping == 0.1
    assert s.robot.q0 == (0.0, 0.1, 0.0)
    assert s.controller.K2 == 0.3
    assert s.delay.T1.kind == "paper38"
    assert s.robot.gravity_compensation == "paper36"
    assert s.name == "renamed"


def test_parse_override_splits_at_the_first_equals_sign():
    assert parse_override("robot.urdf=a=b.urdf") == ("robot.urdf", "a=b.urdf")
    assert parse_override(" t_end = 5 ") == ("t_end", 5)


def test_relative_paths_in_a_file_are_taken_from_its_folder(tmp_path, monkeypatch):
    folder = tmp_path / "exp"
    folder.mkdir()
    (folder / "trace.csv").write_text("0,0.1\n1,0.2\n")
    (folder / "s.toml").write_text(
        '[controller]\nqd = [0.1]\n[delay.T1]\nkind = "trace"\nfile = "trace.csv"\n'
    )
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    s = load_scenario("exp/s.toml")
    assert s.delay.T1.file == str((folder / "trace.csv").resolve())


def test_relative_paths_in_overrides_are_taken_from_the_working_directory(tmp_path, monkeypatch):
    (tmp_path / "mine.urdf").write_text("<robot/>")
    monkeypatch.chdir(tmp_path)
    s = load_scenario(
        _write(tmp_path / "s.toml", "[controller]\nqd = [0.1]\n"), ["robot.urdf=mine.urdf"]
    )
    assert s.robot.urdf == str(tmp_path / "mine.urdf")
    # a robot name is not a path and stays as it is
    assert load_scenario(tmp_path / "s.toml", ["robot.urdf=ur5"]).robot.urdf == "ur5"


def _write(path, text):
    path.write_text(text)
    return path


def _with(key: str, value):
    """MINIMAL with one dotted key set."""
    data = {"controller": dict(MINIMAL["controller"])}
    set_path(data, key, value)
    return data


BAD_VALUES = [
    ("robot.dampign", 0.1, "robot.dampign: unknown key (did you mean 'robot.damping'?)"),
    ("t_ned", 1, "t_ned: unknown key (did you mean 't_end'?)"),
    ("robot.damping", "lots", "robot.damping: expected a number, got string 'lots'"),
    ("robot.damping", True, "robot.damping: expected a number, got boolean True"),
    ("robot.substeps", 1.5, "robot.substeps: expected a whole number, got 1.5"),
    ("robot.q0", "up", "robot.q0: expected a number or a list of numbers, got string 'up'"),
    ("controller.qd", [0.1, "x"], "controller.qd[1]: expected a number, got string 'x'"),
    (
        "robot.lock_joints",
        [1],
        "robot.lock_joints: expected a list of names (strings), got list [1]",
    ),
    ("robot", 3, "robot: expected a table, got 3"),
    ("delay.T1.value", -0.1, "delay.T1.value: must be >= 0 s"),
    ("delay.T2.value", math.inf, "delay.T2.value: must be a finite number"),
    (
        "delay.T1",
        {"kind": "sinusoid", "offset": 0.1, "amplitude": 0.2},
        "delay.T1.offset: must be >= amplitude",
    ),
    ("delay.T1.kind", "trace", "delay.T1.file: must be a CSV file"),
    ("delay.T1.kind", "gaussian", "delay.T1.kind: must be one of"),
    ("controller.b", 0.0, "controller.b: must be > 0"),
    ("controller.b", -0.04, "controller.b: must be > 0"),
    ("controller.K2", [0.1, 0.0], "controller.K2: must be > 0"),
    ("controller.d1", 1.2, "controller.d1: must be in (0, 1]"),
    ("robot.damping", -0.1, "robot.damping: must be >= 0"),
    ("architecture", "wave", "architecture: must be one of"),
    ("dt", 0.0, "dt: must be a finite number > 0 s"),
    ("t_end", -math.inf, "t_end: must be a number > 0 s (inf: until stopped, in real time)"),
    # found by an audit: inf was accepted for these (exit 0 with RuntimeWarnings)
    ("controller.K2", math.inf, "controller.K2: must be a finite number, got inf"),
    ("controller.K2", [0.4, math.inf, 0.6], "controller.K2[1]: must be a finite number, got inf"),
    ("controller.qd", [math.inf], "controller.qd[0]: must be a finite number, got inf"),
    ("robot.q0", [0.0, -math.inf, 0.0], "robot.q0[1]: must be a finite number, got -inf"),
    ("controller.b", math.inf, "controller.b: must be a finite number, got inf"),
    ("robot.damping", math.inf, "robot.damping: must be a finite number, got inf"),
    ("robot.watchdog", math.inf, "robot.watchdog: must be a finite number, got inf"),
    ("robot.damping", 10**400, "robot.damping: must be a finite number, got inf"),
    ("evaluation.divergence_limit", -math.inf, "evaluation.divergence_limit: must be > 0"),
    ("robot.torque_limit", 0.0, "robot.torque_limit: must be > 0 N·m (inf: no limit)"),
    # found by an audit: t_end = 1e-6 gave an IndexError (zero ticks)
    ("t_end", 1e-6, "t_end: must be >= dt (0.001 s): a run has at least one tick"),
    # found by an audit: blackout end = inf gave an OverflowError traceback
    (
        "impairments.T1.blackout",
        [{"start": 1.0, "end": math.inf}],
        "impairments.T1.blackout[0].end: must be a finite number, got inf",
    ),
    (
        "impairments.T2.blackout",
        [{"start": 1.0, "end": 20.0}],
        "impairments.T2.blackout[0]: must be 0 <= start <= end <= t_end (10 s), "
        "got start = 1, end = 20",
    ),
    ("impairments.T1.blackout", [{"start": 2.0, "end": 1.0}], "impairments.T1.blackout[0]: must"),
    ("robot.external_torque.duration", -1.0, "robot.external_torque.duration: must be >= 0 s"),
    # the name is results/<name> and the run's Zenoh key: '../../x' wrote outside results/
    ("name", "../../x", "name: must be a non-empty folder and run name without #$*/?\\, got"),
    ("name", "a*b", "name: must be a non-empty folder and run name"),
    ("name", "", "name: must be a non-empty folder and run name"),
]


@pytest.mark.parametrize(("key", "value", "message"), BAD_VALUES)
def test_bad_scenario_raises_one_line_error_naming_the_key(key, value, message):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(_with(key, value))
    text = str(info.value)
    assert text.startswith(message)
    assert "\n" not in text


@pytest.mark.parametrize(
    ("key", "value"),
    [("robot.torque_limit", math.inf), ("evaluation.divergence_limit", math.inf)],
)
def test_inf_means_no_limit_where_the_field_says_so(key, value):
    s = scenario_from_dict(_with(key, value))
    section, name = key.split(".")
    assert getattr(getattr(s, section), name) == math.inf


def test_t_end_of_one_tick_is_enough():
    assert scenario_from_dict(_with("t_end", 0.001)).steps == 1


def test_a_blackout_may_reach_the_end_of_the_run():
    s = scenario_from_dict(_with("impairments.T1.blackout", [{"start": 9.0, "end": 10.0}]))
    assert s.impairments.T1.blackout[0].end == s.t_end == 10.0


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(_write(tmp_path / "bad.toml", "t_end = = 3\n"))
    with pytest.raises(ScenarioError, match="is a directory, not a scenario file"):
        load_scenario(tmp_path)
    (tmp_path / "latin1.toml").write_bytes(b"name = '\xe9'\n")
    with pytest.raises(ScenarioError, match="not valid TOML: not UTF-8 text"):
        load_scenario(tmp_path / "latin1.toml")
    with pytest.raises(ScenarioError, match=r"--set 'junk': expected KEY=VALUE"):
        load_scenario(_write(tmp_path / "ok.toml", "[controller]\nqd = [0.1]\n"), ["junk"])
    with pytest.raises(ScenarioError, match=r"robot\.q0: is a value, not a table"):
        load_scenario(tmp_path / "ok.toml", ["robot.q0=[0]", "robot.q0.x=1"])
