"""The default layout in the real Rerun viewer: every view's query matches, every view shows data.

Three recordings, as a user makes them: a split run (``wavebed run
scenarios/paper_fig9.toml --rerun save --set t_end=3``) and an in-process
lossy run (``wavebed sim scenarios/lossy_fig8.toml --rerun save``, 5 s: past
the blackout at [4, 4.5) s), and the split run with ``--rerun-every 20``
(every plot keeps one tick in 20). Each is opened in the Rerun viewer (Xvfb +
Mesa's software Vulkan, 1920×1080) and its screenshot is read: every view's
area (placed from the blueprint's shares) must hold plotted content.
The screenshots stay in pytest's tmp dir (their paths are printed).
"""

from __future__ import annotations

import pytest

from robot_side.robots import joint_names, load_model, urdf_path
from tests.recording.rrd_helpers import empty_views, read_rrd
from wavebed.cli import commands as cli
from wavebed.core.scenario_load import load_scenario
from wavebed.recording import screenshot
from wavebed.recording.arm import Arm
from wavebed.recording.view import layout

pytestmark = pytest.mark.slow  # a costly module fixture: the whole module

RUNS = {
    # name: (command, scenario, t_end, split, more options)
    "split_fig9": ("run", "paper_fig9.toml", 3.0, True, ()),
    "sim_lossy_fig8": ("sim", "lossy_fig8.toml", 5.0, False, ()),
    "split_fig9_every_20": ("run", "paper_fig9.toml", 3.0, True, ("--rerun-every=20",)),
}


@pytest.fixture(scope="module")
def recordings(tmp_path_factory, scenarios_dir):
    """name → (run.rrd, the layout its blueprint was built from, the arm's 3D filter)."""
    made = {}
    for name, (command, file, t_end, split, more) in RUNS.items():
        out = tmp_path_factory.mktemp(name)
        args = [command, str(scenarios_dir / file), "--out", str(out), "--no-figure", *more]
        assert cli.main([*args, "--rerun=save", "--set", f"t_end={t_end}"]) == 0
        scenario = load_scenario(scenarios_dir / file)
        names = joint_names(load_model(scenario.robot.urdf))
        plan = layout(names, scenario.architecture == "position_feedback", live=split)
        made[name] = (out / "run.rrd", plan, Arm(urdf_path(scenario.robot.urdf), names).contents)
    return made


@pytest.mark.parametrize("run", list(RUNS))
def test_every_view_query_matches_a_logged_entity_by_rerun_filter_rules(recordings, run):
    rrd, plan, arm_contents = recordings[run]
    got = read_rrd(rrd)
    temporal = set(got.rows)  # entities with rows on the timelines (data, not only a style)
    assert screenshot.unmatched(plan.plots(), temporal) == []
    for expression in (e for e in arm_contents if not e.startswith("-")):  # the URDF: static
        assert any(screenshot.query_matches(expression, e) for e in got.columns), expression


@pytest.mark.parametrize("run", list(RUNS))
def test_every_view_shows_plotted_data_in_the_real_viewer(recordings, display, run, tmp_path):
    rrd, plan, _ = recordings[run]
    png = tmp_path / f"{run}.png"
    assert empty_views(rrd, plan, png, display) == [], f"views without data in {png}"


def test_a_filter_matches_a_path_or_its_subtree_as_rerun_documents():
    # https://rerun.io/docs/reference/entity-queries: "/**" matches self and any child
    assert screenshot.query_matches("/world/**", "/world")
    assert screenshot.query_matches("/world/**", "/world/car/driver")
    assert not screenshot.query_matches("/world/**", "/worlds")
    assert screenshot.query_matches("+ /a/b", "/a/b") and not screenshot.query_matches("/a", "/a/b")


def test_a_star_inside_a_path_is_refused_as_rerun_does_not_support_it():
    # the old default views used these; the viewer said "Does not match any entity"
    for expression in ("/robot/joint/*/tau_motor", "/netem/*/packets/**"):
        with pytest.raises(ValueError, match="trailing"):
            screenshot.query_matches(expression, "/robot/joint/0/tau_motor")


def test_the_default_layout_lists_no_view_twice_and_names_every_series_once():
    plan = layout(("yaw", "shoulder", "elbow"), feedback=True, live=True)
    titles = [p.title for p in plan.plots()]
    assert len(titles) == len(set(titles)) == 14
    for plot in plan.plots():
        names = [s.name for s in plot.series]
        assert len(names) == len(set(names)), plot.title
        assert plot.title.endswith(")"), f"{plot.title}: no unit"
    paths = [s.path for p in plan.plots() for s in p.series]
    assert len(paths) == len(set(paths))  # one view, one name and one colour per signal
