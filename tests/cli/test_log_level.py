"""``--log-level``: standard logging, configured once at the entry point (real CLI)."""

from __future__ import annotations

import pytest

from tests.cli.test_cli import wavebed

SWEEP = (
    "sweep",
    "scenarios/paper_fig6.toml",
    "--set",
    "t_end=0.5",
    "--grid",
    "controller.K2=0.2,0.3",
)


@pytest.mark.slow
def test_debug_before_or_after_the_command_logs_the_options():
    for args in (
        ("--log-level", "debug", "check", "paper_fig6"),
        ("check", "paper_fig6", "--log-level=debug"),
    ):
        done = wavebed(*args)
        assert done.returncode == 0, done.stderr
        assert "wavebed check: {" in done.stderr
        assert "[applies]" in done.stdout  # the command's result is unchanged


@pytest.mark.slow
def test_default_level_is_info_and_shows_no_debug():
    done = wavebed("check", "paper_fig6")
    assert done.returncode == 0 and done.stderr == ""


@pytest.mark.parametrize("where", ["top", "command"])
def test_bad_level_is_argparse_one_line_error_exit_2(where):
    args = ("--log-level", "loud", "check", "paper_fig6")
    if where == "command":
        args = ("check", "paper_fig6", "--log-level", "loud")
    done = wavebed(*args)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--log-level: invalid choice: 'loud'" in lines[0]


@pytest.mark.slow
def test_warning_level_hides_the_sweeps_progress_line_not_its_result(tmp_path):
    out = ("--out", str(tmp_path / "sweep"))
    assert wavebed(*SWEEP, *out).returncode == 0
    again = wavebed(*SWEEP, *out)  # resumes: every row already done, said at info
    assert "sweep: 2 of 2 runs already done, skipped" in again.stderr
    quiet = wavebed("--log-level", "warning", *SWEEP, *out)
    assert quiet.returncode == 0
    assert "already done, skipped" not in quiet.stderr
    assert "2 runs (2 already done, 0 run now)" in quiet.stdout
