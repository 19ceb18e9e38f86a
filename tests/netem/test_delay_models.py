"""Delay models T(t): the paper's presets (37)/(38), sinusoids, and CSV traces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netem.delay import PAPER_PRESETS, SinusoidDelay, TraceDelay, make_delay, scenario_delay
from netem.link import Link
from wavebed.core.scenario import DelayConfig
from wavebed.core.scenario_load import scenario_from_dict
from wavebed.core.schema import ScenarioError

T = np.linspace(0.0, 12.0, 12001)


@pytest.mark.parametrize(
    ("preset", "T1_formula", "T2_formula"),
    [
        # (37): T1 = 0.15 + 0.10 sin(2π/3 t), T2 = 0.15 − 0.10 sin(2π/3 t)
        (
            "paper37",
            lambda t: 0.15 + 0.10 * np.sin(2 / 3 * np.pi * t),
            lambda t: 0.15 - 0.10 * np.sin(2 / 3 * np.pi * t),
        ),
        # (38): T1 = 0.15 + 0.10 sin(5π/3 t), T2 = 0.23 − 0.19 sin(5π/3 t)
        (
            "paper38",
            lambda t: 0.15 + 0.10 * np.sin(5 / 3 * np.pi * t),
            lambda t: 0.23 - 0.19 * np.sin(5 / 3 * np.pi * t),
        ),
    ],
)
def test_paper_presets_are_equations_37_and_38(preset, T1_formula, T2_formula):
    T1 = make_delay(DelayConfig(kind=preset), "T1")
    T2 = make_delay(DelayConfig(kind=preset), "T2")
    # same formula, differently rounded (2π·f vs (2/3)π): a few ulps of 0.4 s
    np.testing.assert_allclose(T1.over(T), T1_formula(T), rtol=0, atol=1e-15)
    np.testing.assert_allclose(T2.over(T), T2_formula(T), rtol=0, atol=1e-15)
    assert [T1(t) for t in T[::997]] == list(T1.over(T[::997]))  # scalar and vector agree


@pytest.mark.parametrize(
    ("key", "max_rate", "max_delay"),
    [
        (("paper37", "T1"), 0.10 * 2 * math.pi / 3, 0.25),  # 0.2094: d = 0.8 meets (20)
        (("paper37", "T2"), 0.10 * 2 * math.pi / 3, 0.25),
        (("paper38", "T1"), 0.10 * 5 * math.pi / 3, 0.25),
        (("paper38", "T2"), 0.19 * 5 * math.pi / 3, 0.42),  # 0.9948, Sec. V
    ],
)
def test_paper_preset_bounds(key, max_rate, max_delay):
    delay = PAPER_PRESETS[key]
    assert delay.max_rate == pytest.approx(max_rate, rel=1e-12)
    assert delay.max_delay == pytest.approx(max_delay, rel=1e-12)
    # the bounds are tight: a fine grid gets within (grid step)·max|T̈| of them
    rate = np.max(np.diff(delay.over(T)) / np.diff(T))
    assert rate == pytest.approx(max_rate, rel=1e-4)
    assert np.max(delay.over(T)) == pytest.approx(max_delay, rel=1e-6)


def test_paper38_T2_rate_matches_the_papers_0_9948():
    # Sec. V: "the maximum rate of change of T2(t) is 0.9948"
    assert round(PAPER_PRESETS[("paper38", "T2")].max_rate, 4) == 0.9948


@pytest.mark.parametrize(("preset", "T_M"), [("paper37", 0.30), ("paper38", 0.47)])
def test_round_trip_bound_T_M_matches_section_V(preset, T_M):
    # Sec. V: T_M = max(T1 + T2) = 0.3 s for (37) and 0.47 s for (38)
    total = PAPER_PRESETS[(preset, "T1")].over(T) + PAPER_PRESETS[(preset, "T2")].over(T)
    assert np.max(total) == pytest.approx(T_M, abs=1e-6)  # grid reaches the peak to 1e-6 s


def test_sinusoid_config_builds_the_formula():
    delay = make_delay(
        DelayConfig(kind="sinusoid", offset=0.2, amplitude=0.05, frequency=2.0, phase=0.5), "T1"
    )
    assert isinstance(delay, SinusoidDelay)
    assert delay(0.3) == pytest.approx(0.2 + 0.05 * math.sin(2 * math.pi * 2.0 * 0.3 + 0.5))
    assert (delay.min_delay, delay.max_delay) == pytest.approx((0.15, 0.25))


# -- CSV traces ---------------------------------------------------------------


def _trace(tmp_path, text: str, name: str = "trace.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_trace_interpolates_linearly_and_holds_the_ends(tmp_path):
    path = _trace(tmp_path, "t,delay\n0.0,0.10\n1.0,0.30\n3.0,0.20\n")
    delay = TraceDelay.from_csv(path)
    samples = {-1.0: 0.10, 0.0: 0.10, 0.25: 0.15, 1.0: 0.30, 2.0: 0.25, 3.0: 0.20, 10.0: 0.20}
    for t, expected in samples.items():
        assert delay(t) == pytest.approx(expected, abs=1e-15), t
    np.testing.assert_allclose(delay.over(np.array(list(samples))), list(samples.values()))
    assert (delay.min_delay, delay.max_delay) == (0.10, 0.30)
    assert delay.max_rate == pytest.approx(0.20)  # the steepest rise, 0.2 s over 1 s


def test_trace_loops_with_the_period_of_its_last_time(tmp_path):
    path = _trace(tmp_path, "0,0.1\n1,0.3\n2,0.1\n")
    delay = TraceDelay.from_csv(path, loop=True)
    for t in (0.5, 1.5, 0.25):
        for period in range(4):
            assert delay(t + 2.0 * period) == pytest.approx(delay(t), abs=1e-12)
    assert delay(4.5) == pytest.approx(0.2)
    assert TraceDelay.from_csv(path, loop=False)(4.5) == pytest.approx(0.1)  # held, not looped


def test_looped_trace_that_jumps_up_at_the_wrap_has_unbounded_rate(tmp_path):
    # 0.3 → 0.1 over 1 s, then back to 0.3 at once: Ṫ is unbounded at each wrap,
    # so (19) fails; without loop the trace only falls (max Ṫ = 0).
    path = _trace(tmp_path, "0,0.3\n1,0.1\n")
    assert TraceDelay.from_csv(path, loop=True).max_rate == math.inf
    assert TraceDelay.from_csv(path, loop=False).max_rate == 0.0


def test_trace_skips_a_header_and_comment_lines(tmp_path):
    plain = TraceDelay.from_csv(_trace(tmp_path, "0,0.1\n2,0.2\n", "plain.csv"))
    fancy = TraceDelay.from_csv(
        _trace(tmp_path, "# recorded on lo\ntime_s,delay_s\n\n0,0.1\n# gap\n2,0.2\n", "fancy.csv")
    )
    assert (fancy.times, fancy.delays) == (plain.times, plain.delays) == ([0.0, 2.0], [0.1, 0.2])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "needs at least one"),
        ("t,delay\n", "needs at least one"),
        ("0,0.1\n1\n", "every row must be 't,delay'"),
        ("0,0.1\n1,fast\n", "every row must be 't,delay'"),
        ("0,0.1\n1,0.2\n1,0.3\n", "times must increase strictly"),
        ("0,0.1\n2,0.2\n1,0.3\n", "times must increase strictly"),
        ("0,0.1\n1,-0.05\n", "delays must be >= 0"),
        ("0,0.1\n1,inf\n", "finite"),
        ("0,nan\n1,0.1\n", "finite"),
    ],
)
def test_bad_trace_file_is_a_scenario_error(tmp_path, text, message):
    with pytest.raises(ScenarioError, match=message):
        TraceDelay.from_csv(_trace(tmp_path, text))


def test_missing_trace_file_is_a_scenario_error_naming_the_file(tmp_path):
    missing = tmp_path / "nope.csv"
    with pytest.raises(ScenarioError, match=r"nope\.csv"):
        make_delay(DelayConfig(kind="trace", file=str(missing)), "T1")


def test_looped_trace_needs_a_positive_period():
    with pytest.raises(ScenarioError, match="last time > 0"):
        TraceDelay([0.0], [0.1], loop=True)


# -- a delay is bounded by the run -----------------------------------------


@pytest.mark.parametrize(
    ("delay", "reaches"),
    [
        # a constant 1e6 s hung a 0.5 s run: 1e9 steps to find the first release tick
        ({"kind": "constant", "value": 1e6}, "1e+06"),
        ({"kind": "sinusoid", "offset": 0.3, "amplitude": 0.25, "frequency": 1.0}, "0.55"),
        ({"kind": "paper38"}, "0.42"),  # T2 = 0.23 + 0.19 at its peak, eq. (38)
    ],
)
def test_a_delay_that_reaches_t_end_is_refused(delay, reaches):

    scenario = scenario_from_dict(
        {"t_end": 0.4, "controller": {"qd": [0.1]}, "delay": {"T2": delay}}
    )
    with pytest.raises(ScenarioError) as info:
        scenario_delay(scenario, "T2")
    assert str(info.value) == (
        f"delay.T2: the delay must stay below t_end (0.4 s) but reaches {reaches} s: a sample "
        "delayed that long cannot arrive within the run (lengthen t_end or shorten the delay)"
    )


def test_a_trace_that_reaches_t_end_is_refused(tmp_path):

    (tmp_path / "trace.csv").write_text("0,0.1\n1,5.0\n")
    config = {"kind": "trace", "file": str(tmp_path / "trace.csv")}
    scenario = scenario_from_dict(
        {"t_end": 2.0, "controller": {"qd": [0.1]}, "delay": {"T1": config}}
    )
    with pytest.raises(ScenarioError, match=r"^delay.T1: .* but reaches 5 s"):
        scenario_delay(scenario, "T1")


def test_a_delay_below_t_end_is_kept_and_builds_the_link():

    scenario = scenario_from_dict(
        {"t_end": 0.4, "controller": {"qd": [0.1]}, "delay": {"T1": {"value": 0.399}}}
    )
    assert Link.for_channel(scenario, "T1").schedule.release_tick(0) == 399


def test_a_trace_in_milliseconds_is_refused_with_a_message_about_units(tmp_path):
    # a ping log in ms (T_M would read 148 s): refused, not run as seconds
    path = _trace(tmp_path, "t,delay\n0,120\n0.5,148\n1,130\n", "ms.csv")
    with pytest.raises(ScenarioError) as err:
        TraceDelay.from_csv(path)
    assert str(err.value) == (
        f"delay trace {path}: a delay of 148 s; the rows are 't,delay' in seconds: "
        "is this trace in milliseconds? (divide by 1000)"
    )
    seconds = _trace(tmp_path, "t,delay\n0,0.120\n0.5,0.148\n", "s.csv")
    assert TraceDelay.from_csv(seconds).max_delay == pytest.approx(0.148)


@pytest.mark.parametrize(
    ("header", "column", "unit"),
    [
        ("t,delay_ms", "delay", "ms"),
        ("t,ms", "delay", "ms"),
        ("t,delay [ms]", "delay", "ms"),
        ("t,latency (us)", "delay", "us"),
        ("t_ms,delay", "time", "ms"),
    ],
)
def test_a_header_naming_a_unit_other_than_seconds_is_refused(tmp_path, header, column, unit):
    # small values in ms (2-8 ms) pass the 10 s guess: the header gives them away
    path = _trace(tmp_path, f"{header}\n0,2\n0.5,8\n1,3\n", "ms.csv")
    with pytest.raises(ScenarioError) as err:
        TraceDelay.from_csv(path)
    message = str(err.value)
    assert f"({unit}); the {column} column must be in seconds" in message
    assert "\n" not in message


@pytest.mark.parametrize("header", ["t,delay", "time_s,delay_s", "t [s],delay (sec)", "t,one-way"])
def test_a_header_in_seconds_or_without_a_unit_is_read(tmp_path, header):
    path = _trace(tmp_path, f"{header}\n0,0.002\n0.5,0.008\n", "s.csv")
    assert TraceDelay.from_csv(path).max_delay == pytest.approx(0.008)


def test_the_command_refuses_the_ms_trace_of_the_audit_in_one_line(tmp_path):
    from wavebed.cli import main

    (tmp_path / "hdr_ms.csv").write_text("t,delay_ms\n0,2\n0.5,8\n1,3\n")
    sets = ["--set", 'delay.T1.kind="trace"', "--set", f'delay.T1.file="{tmp_path}/hdr_ms.csv"']
    assert main(["sim", "paper_fig6", *sets, "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o" / "summary.json").exists()
