"""Clock offsets between a side and the proxy: the join's NTP-style exchange, the
margin rule, the exchange repeated during a real-time run, and a side whose clock
is injected off, or drifting (docs/ARCHITECTURE.md "Beyond one machine")."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from tests.split.helpers import ROOT
from tests.split.nodes import Session
from wavebed.split.protocol import wire
from wavebed.split.session.clock_offset import RunOffsets, answer, assess, estimate, request_receipt
from wavebed.split.side.join import Start

FIG9 = ROOT / "scenarios" / "paper_fig9.toml"
STAMP_SLACK_MS = 1.0  # the side stamps t4 just after its recv returns: a loaded VM adds that


def test_the_four_stamps_give_the_offset_and_the_round_trip():
    # side 3 ms ahead, 1 ms each way, the proxy holds the HELLO 10 ms before its START
    t1 = 100.003  # side clock
    t2, t3 = 100.001, 100.011  # proxy clock
    t4 = 100.012 + 0.003  # side clock
    offset, round_trip = estimate(t1, t2, t3, t4)
    assert offset == pytest.approx(0.003, abs=1e-9)
    assert round_trip == pytest.approx(0.002, abs=1e-9)


def test_the_rule_warns_above_the_margin_and_when_less_than_half_is_left():
    margin = 0.005
    assert assess(0.001, 0.001, margin)["warning"] is None  # 1.5 ms of 5: fine
    half = assess(0.002, 0.002, margin)["warning"]  # 3 ms worst case: < half left
    assert half is not None and "less than half of the playout margin" in half
    above = assess(-0.008, 0.002, margin)
    assert "exceeds the playout margin 5.00 ms" in above["warning"]
    assert above["offset_ms"] == pytest.approx(-8) and above["uncertainty_ms"] == pytest.approx(1)
    # an offset that may exceed the margin only through its uncertainty: not "exceeds"
    assert "less than half" in assess(0.004, 0.004, margin)["warning"]


US = 1e-3  # ms: the stamps are wall-clock seconds (~1.8e9), float64 resolves ~0.24 µs there


def _run_offsets(margin: float = 0.02, joined: dict | None = None) -> tuple[RunOffsets, list]:
    said: list[str] = []
    start = Start(7, time.time() + 0.5, 0, margin, clock_offset=joined)
    return RunOffsets(start, 0.0, 0.0, said.append), said


def _exchange(offsets: RunOffsets, theta: float, there: float, back: float) -> None:
    """One request and its answer through the wire: the proxy's clock ``theta`` s
    behind the side's, ``there`` and ``back`` s of transit each way."""
    offsets.next_request = 0.0  # due now
    request = wire.decode(offsets.request(), 7)
    assert request.channel == wire.Channel.CONTROL and request.flags == wire.Flag.CLOCK
    t1, _ = request_receipt(request)
    t2 = t1 - theta + there
    heartbeat = wire.Frame(
        channel=wire.Channel.CONTROL, flags=wire.Flag.HEARTBEAT, session=7, seq=0, send_tick=-1
    )
    reply = wire.decode(answer(heartbeat, (t1, t2)), 7)
    assert reply.flags == wire.Flag.HEARTBEAT | wire.Flag.CLOCK
    assert reply.payload[2] == pytest.approx(time.time(), abs=1.0)  # t3: the proxy's clock
    t3 = t2 + 0.001  # the test's proxy clock instead: 1 ms after the request came
    offsets.now = lambda: t3 + theta + back  # type: ignore[method-assign]  # t4, side clock
    assert offsets.answer(np.array([*reply.payload[:2], t3]))


def test_the_run_time_filter_keeps_the_smallest_round_trip_and_follows_a_step():
    offsets, said = _run_offsets()
    _exchange(offsets, 0.002, 0.0005, 0.0005)  # 1 ms round trip: exact
    _exchange(offsets, 0.002, 0.0005, 0.0105)  # a late answer: θ 5 ms off, 11 ms round trip
    report = offsets.report()
    assert report["exchanges"] == 2 and report["offset_last_ms"] == pytest.approx(2, abs=US)
    assert report["jitter_ms"] == pytest.approx(5 / 2**0.5, abs=US)  # the raw 7 ms about 2
    for _ in range(8):  # the clock steps to 9.5 ms: the window (8 exchanges) lets the old go
        _exchange(offsets, 0.0095, 0.001, 0.001)
    report = offsets.report()
    assert report["offset_last_ms"] == pytest.approx(9.5, abs=US)
    assert report["offset_min_ms"] == pytest.approx(2, abs=US)
    assert report["offset_max_ms"] == pytest.approx(9.5, abs=US)
    assert report["uncertainty_ms"] == pytest.approx(1, abs=US)
    # 9.5 ms ± 1 ms of 20: less than half left, said once, in one line
    assert len(said) == 1 and "less than half of the playout margin 20.00 ms" in said[0]
    assert said[0].startswith("warning: during the run (at ") and "\n" not in said[0]
    assert report["warning"] in said[0]


def test_the_run_repeats_no_warning_the_join_has_said_and_ignores_strange_answers():
    joined = assess(0.050, 0.001, 0.02)  # the join said "exceeds"
    offsets, said = _run_offsets(joined={**joined, "warning": joined["warning"]})
    _exchange(offsets, 0.050, 0.0005, 0.0005)
    assert said == [] and offsets.report()["offset_last_ms"] == pytest.approx(50, abs=US)
    assert not offsets.answer([123.0, 1.0, 2.0])  # answers no request of this side's


def _side_report(out, role: str) -> dict:
    return json.loads((out / "summary.json").read_text())["split"][role]


def _netem_direction(out, direction: str) -> dict:
    return _side_report(out, "netem")["directions"][direction]


@pytest.mark.slow
def test_an_offset_below_the_margin_is_harmless_and_one_above_it_makes_late_packets(tmp_path):
    """Margin 20 ms; the controller's clock 5 ms behind (below it), the robot's 50 ms
    ahead (above it): every sample reaches the robot after its tick."""
    common = ("--mode", "realtime", "--margin", "0.02", "--set", "t_end=2")
    session = Session(tmp_path, f"offset-{time.time_ns()}", *common, scenario=FIG9)
    try:
        session.proxy()
        robot = session.side("robot", "--clock-offset-ms", "50")
        controller = session.side("controller", "--clock-offset-ms", "-5")
        codes = {node.role: node.finish(timeout=120) for node in session.nodes}
    finally:
        session.kill_all()
    assert all(code == 0 for code, _ in codes.values()), codes
    for node, injected in ((robot, 50.0), (controller, -5.0)):
        report = _side_report(tmp_path, node.role)["clock_offset"]
        assert report["injected_ms"] == injected and report["margin_ms"] == pytest.approx(20)
        # the true offset lies within the estimate ± half the round trip
        bound = report["uncertainty_ms"] + STAMP_SLACK_MS
        assert abs(report["offset_ms"] - injected) <= bound, report
    robot_side, controller_side = (_side_report(tmp_path, r) for r in ("robot", "controller"))
    assert "exceeds the playout margin 20.00 ms" in robot_side["clock_offset"]["warning"]
    assert "warning: clock offset +" in codes["robot"][1]  # said, not only written down
    assert robot_side["packets_late"] >= 0.9 * robot_side["packets_received"] > 0
    # 5 ms of 20: no sample late for that reason. A sample the proxy sent in time has
    # 15 ms to spare at the controller; only one sent late (a stall of the proxy, counted
    # by it) can be late there: on a quiet machine none is (bench/realtime_timing.py), on
    # a shared CI machine stalls of 0.1-0.6 s were seen
    to_controller = _netem_direction(tmp_path, "robot->controller")
    assert controller_side["packets_late"] <= to_controller["forwarded_after_due"], to_controller
    assert "exceeds" not in (controller_side["clock_offset"]["warning"] or "")
    # measured again during the run, the same offsets; the join's warning not repeated
    for side, injected in ((robot_side, 50.0), (controller_side, -5.0)):
        run = side["clock_offset"]["run"]
        assert run["exchanges"] >= 5, run
        assert abs(run["offset_last_ms"] - injected) <= run["uncertainty_ms"] + STAMP_SLACK_MS
    # the robot's "exceeds" was said at join, never again; the controller's 5 ms stays
    # quiet unless a stalled exchange's round trip leaves it less than half the margin
    assert robot_side["clock_offset"]["run"]["warning"] is None
    run_warning = controller_side["clock_offset"]["run"]["warning"]
    assert run_warning is None or "less than half" in run_warning, run_warning
    assert codes["robot"][1].count("warning: clock offset") == 1


@pytest.mark.slow
def test_the_run_time_estimate_follows_a_drifting_clock_and_warns_once(tmp_path):
    """Margin 20 ms. The controller's clock starts 5 ms behind and gains 8000 ppm
    (8 ms a second) from tick 0: +19 ms after the 3 s of the run, so less than half
    the margin is left after ~1.9 s, never none (the filter lags by at most its window,
    0.8 s: 6.4 ms, so its estimate passes 10 ms too). The robot's clock is the
    proxy's: its estimate stays near 0."""
    common = ("--mode", "realtime", "--margin", "0.02", "--set", "t_end=3")
    session = Session(tmp_path, f"drift-{time.time_ns()}", *common, scenario=FIG9)
    try:
        session.proxy()
        session.side("robot")
        session.side("controller", "--clock-offset-ms", "-5", "--clock-drift-ppm", "8000")
        codes = {node.role: node.finish(timeout=120) for node in session.nodes}
    finally:
        session.kill_all()
    assert all(code == 0 for code, _ in codes.values()), codes
    controller = _side_report(tmp_path, "controller")["clock_offset"]
    run = controller["run"]
    # −5 ms of 20 at join: quiet, unless a stalled exchange's round trip leaves the
    # estimate less than half the margin (seen once in CI: +2.30 ± 8.44 ms)
    stalled = abs(controller["offset_ms"]) + controller["uncertainty_ms"] > 10
    warned = controller["warning"]
    assert warned is None or (stalled and "less than half" in warned), controller
    assert run["exchanges"] >= 10 and run["injected_drift_ppm"] == 8000, run
    # it followed: the last estimate is the best of the last 8 exchanges (2.2-3.0 s), where
    # the truth is 12.6-19 ms; it lies within the estimate ± its uncertainty (a stalled
    # exchange widens that, never breaks it)
    truth_ms, spread_ms = 15.8, 3.2
    bound = run["uncertainty_ms"] + spread_ms + STAMP_SLACK_MS
    assert abs(run["offset_last_ms"] - truth_ms) <= bound and run["offset_min_ms"] < 0, run
    # said once: during the run, or already at join when a stalled join exchange warned
    # (then the run does not repeat it)
    stderr = codes["controller"][1]
    if warned is None:
        assert "less than half of the playout margin 20.00 ms" in run["warning"]
        assert stderr.count("warning: during the run") == 1, stderr
    else:
        assert run["warning"] is None or "less than half" in run["warning"], run
        said = stderr.count("warning: during the run") + stderr.count("warning: clock offset")
        assert said == 1, stderr
    robot = _side_report(tmp_path, "robot")["clock_offset"]["run"]
    assert robot["exchanges"] >= 10 and robot["warning"] is None, robot
    assert abs(robot["offset_last_ms"]) <= robot["uncertainty_ms"] + STAMP_SLACK_MS, robot


def test_the_clock_offset_option_is_for_real_time_sides_only(tmp_path):
    from tests.split.helpers import run_cli

    netem = run_cli("netem", str(FIG9), "--mode", "realtime", "--clock-offset-ms", "3")
    assert netem.returncode == 2 and "robot and controller only" in netem.stderr
    robot = run_cli("robot", str(FIG9), "--clock-offset-ms", "3", "--out", str(tmp_path))
    assert robot.returncode == 2 and "only real time has clocks" in robot.stderr
    drift = run_cli("controller", str(FIG9), "--clock-drift-ppm", "50", "--out", str(tmp_path))
    assert drift.returncode == 2 and "--clock-drift-ppm: only real time" in drift.stderr
