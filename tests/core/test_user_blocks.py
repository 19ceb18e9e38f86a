"""A new user's wrong blocks, as ``wavebed sim`` refuses them at load: one line that
names the key the user set, the rule or the other side's width, and what to do.

The blocks are classes of this module, named as ``tests.core.test_user_blocks:Class``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pytest

from examples.friction_plant import FrictionRobotSide
from wavebed.cli import main
from wavebed.core.ports import Output, Ports, Sample, signal_widths
from wavebed.core.resolved import ResolvedScenario
from wavebed.core.scattering import WaveImpedance

HERE = "tests.core.test_user_blocks"


class PDSignals(NamedTuple):
    v2: np.ndarray
    uc: np.ndarray
    yc: np.ndarray
    z2: np.ndarray
    xc: np.ndarray


class ZeroOnStalePD:
    """A new user's PD controller (docs' protocol): its loss policy is the scenario's,
    but a stale tick always takes the wave as zero (right under "zero" only)."""

    def __init__(self, resolved: ResolvedScenario):
        c, n = resolved.scenario.controller, resolved.n
        self.n, self.dt, self.qd = n, resolved.scenario.dt, resolved.qd
        self.K1, self.K2 = resolved.K1, resolved.K2
        self.impedance = WaveImpedance(c.b * 2.0)  # b ≠ K1: the wave sent depends on v2
        self.xc = np.array(resolved.xc0, dtype=float)
        widths = signal_widths(PDSignals._fields, n)
        self.ports = Ports(n, n, widths, wave=n, loss_policy=c.loss_policy)

    def wave(self, received: Sample) -> np.ndarray:
        return received.value if received.fresh else np.zeros(self.n)

    def step(self, tick: int, received: Sample) -> Output:
        v2, w = self.wave(received), self.K2 * (self.xc - self.qd)
        uc = (self.impedance.root * v2 - w) / (self.K1 + self.impedance.b)
        yc = self.K1 * uc + w
        z2 = self.impedance.returned_wave(yc, uc)
        xc, self.xc = self.xc, self.xc + uc * self.dt
        return Output(z2, PDSignals(v2, uc, yc, z2, xc))

    def diverged(self, limit: float) -> bool:
        return False


class HoldingPD(ZeroOnStalePD):
    """Uses the held wave on a stale tick (right under "hold" only)."""

    def wave(self, received: Sample) -> np.ndarray:
        return received.value


class WidePD(HoldingPD):
    """Declares and sends 2n floats; the robot side takes n."""

    def __init__(self, resolved: ResolvedScenario):
        super().__init__(resolved)
        p = self.ports
        self.ports = Ports(p.received, 2 * p.sent, p.signals, p.wave, p.loss_policy)

    def step(self, tick: int, received: Sample) -> Output:
        out = super().step(tick, received)
        return Output(np.concatenate((out.sent, out.sent)), out.signals)


class WideRobot(FrictionRobotSide):
    """A robot side that declares and sends 2n floats up; the controller side takes n."""

    def __init__(self, resolved, model):
        super().__init__(resolved, model)
        p = self.ports
        self.ports = Ports(p.received, 2 * p.sent, p.signals, p.wave, p.loss_policy, p.torque)

    def step(self, tick: int, received: Sample) -> Output:
        out = super().step(tick, received)
        return Output(np.concatenate((out.sent, out.sent)), out.signals)


class ShortQRobot(FrictionRobotSide):
    """Its signal q is one float short of its declared width."""

    def step(self, tick: int, received: Sample) -> Output:
        out = super().step(tick, received)
        return Output(out.sent, out.signals._replace(q=out.signals.q[:-1].copy()))


class NoPorts:
    def __init__(self, resolved: ResolvedScenario):
        self.n = resolved.n

    def step(self, tick: int, received: Sample) -> Output:
        return Output(np.zeros(self.n), ())

    def diverged(self, limit: float) -> bool:
        return False


class ReturnsATuple(HoldingPD):
    def step(self, tick: int, received: Sample):  # type: ignore[override]
        out = super().step(tick, received)
        return out.sent, out.signals


class SendsAList(HoldingPD):
    def step(self, tick: int, received: Sample) -> Output:
        out = super().step(tick, received)
        return Output(list(out.sent), out.signals)


class SignalsAsADict(HoldingPD):
    def step(self, tick: int, received: Sample) -> Output:
        out = super().step(tick, received)
        return Output(out.sent, out.signals._asdict())


class ReceivesTwiceAsMuch(HoldingPD):
    """Declares received = 2n but computes with n: its step raises under the checker."""

    def __init__(self, resolved: ResolvedScenario):
        super().__init__(resolved)
        p = self.ports
        self.ports = Ports(2 * p.received, p.sent, p.signals, p.wave, p.loss_policy)


class ClashSignals(NamedTuple):
    v2: np.ndarray
    uc: np.ndarray
    yc: np.ndarray
    z2: np.ndarray
    q: np.ndarray  # the robot side's name


class NamesItsStateQ(HoldingPD):
    """Logs its state xc as q, the robot side's name."""

    def __init__(self, resolved: ResolvedScenario):
        super().__init__(resolved)
        widths = signal_widths(ClashSignals._fields, self.n)
        self.ports = Ports(self.n, self.n, widths, wave=self.n, loss_policy=self.ports.loss_policy)

    def step(self, tick: int, received: Sample) -> Output:
        out = super().step(tick, received)
        return Output(out.sent, ClashSignals(*out.signals))


class OnlyZ2(NamedTuple):
    z2: np.ndarray


class LogsOnlyWhatItSends(HoldingPD):
    """Logs z2 alone: the analysis has no uc, yc, v2 or xc to read."""

    def __init__(self, resolved: ResolvedScenario):
        super().__init__(resolved)
        widths = signal_widths(OnlyZ2._fields, self.n)
        self.ports = Ports(self.n, self.n, widths, wave=self.n, loss_policy=self.ports.loss_policy)

    def step(self, tick: int, received: Sample) -> Output:
        return Output(super().step(tick, received).sent.copy(), OnlyZ2(np.zeros(self.n)))


class PerJointKineticEnergy(FrictionRobotSide):
    """Declares kinetic_energy per joint (the analysis sums a scalar)."""

    def __init__(self, resolved, model):
        super().__init__(resolved, model)
        p, n = self.ports, resolved.n
        signals = tuple((name, n if name == "kinetic_energy" else w) for name, w in p.signals)
        self.ports = Ports(p.received, p.sent, signals, p.wave, p.loss_policy, p.torque)
        self.n = n

    def step(self, tick: int, received: Sample) -> Output:
        out = super().step(tick, received)
        energy = np.full(self.n, out.signals.kinetic_energy / self.n)
        return Output(out.sent, out.signals._replace(kinetic_energy=energy))


def _refused(tmp_path, capsys, *sets: str, scenario: str = "paper_fig6") -> str:
    """The one line ``wavebed sim`` prints refusing the scenario with ``sets`` (exit 2)."""
    argv = ["sim", scenario, "--set", "t_end=1", "--out", str(tmp_path / "out")]
    for item in sets:
        argv += ["--set", item]
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert not (tmp_path / "out").exists()
    return line


def _block(key: str, cls: type) -> str:
    return f'{key}.block="{HERE}:{cls.__name__}"'


def test_a_stale_tick_that_does_not_hold_names_the_hold_policy_and_the_fix(tmp_path, capsys):
    # was: "breaks the block contract, stale tick: a stale tick did not hold (v2)"
    line = _refused(tmp_path, capsys, _block("controller", ZeroOnStalePD))
    assert line.startswith(f"wavebed: error: controller.block: {HERE}:ZeroOnStalePD breaks the")
    assert "stale tick: tick 5: under loss policy 'hold' (ports.loss_policy)" in line
    assert "must hold its wave input: use the held received.value as a fresh tick would" in line
    assert "; sent was [" in line and "a fresh tick's [" in line  # what the block did
    assert "read received.value whether fresh or not" in line  # the fix, or:
    assert 'declare another loss policy: ports.loss_policy = "zero"' in line
    assert line.endswith("and the scenario's controller.loss_policy if the block reads it there")


@pytest.mark.parametrize(
    ("policy", "must", "fix"),
    [
        ("zero", "must take its incoming wave as zero", "use zeros for the wave part"),
        (
            "passive_hold",
            "scales the held wave by α ∈ [0, 1] within the unused energy delivered",
            'wavebed.core.loss.LossPolicy("passive_hold"): feed(received.unused_energy)',
        ),
    ],
)
def test_a_stale_tick_that_holds_names_the_policy_it_breaks_and_the_fix(
    tmp_path, capsys, policy, must, fix
):
    sets = (_block("controller", HoldingPD), f'controller.loss_policy="{policy}"')
    line = _refused(tmp_path, capsys, *sets)
    assert f"stale tick: tick 5: under loss policy {policy!r} (ports.loss_policy)" in line
    assert must in line and fix in line
    assert "changed with the held wave received.value[:3]" in line
    assert "declare another loss policy" in line


def test_a_controller_of_the_wrong_width_is_named_with_what_the_robot_sends_and_why(
    tmp_path, capsys
):
    # was: "robot.block: sends 6 floats a tick, the controller receives 3" (robot.block unset)
    sets = (_block("controller", HoldingPD), 'architecture="position_feedback"')
    line = _refused(tmp_path, capsys, *sets)
    assert line == (
        f"wavebed: error: controller.block: {HERE}:HoldingPD receives 3 floats a tick (its "
        "ports.received), the robot side sends 6: the shipped robot side under architecture = "
        "'position_feedback' with 3 joints sends the wave v1 (3) then q (3) "
        "(wavebed/core/messages.py); declare ports.received = 6 and read them in that order"
    )


def test_a_controller_sending_too_much_is_named_with_what_the_robot_takes(tmp_path, capsys):
    line = _refused(tmp_path, capsys, _block("controller", WidePD))
    assert line.startswith(f"wavebed: error: controller.block: {HERE}:WidePD sends 6 floats")
    assert "the robot side receives 3: the shipped robot side under architecture = " in line
    assert "takes the wave z2 (3)" in line and "declare ports.sent = 3" in line


def test_a_robot_sending_too_much_is_named_with_what_the_controller_takes(tmp_path, capsys):
    line = _refused(tmp_path, capsys, _block("robot", WideRobot))
    assert line.startswith(f"wavebed: error: robot.block: {HERE}:WideRobot sends 6 floats")
    assert "the shipped controller side under architecture = 'scattering'" in line
    assert "takes the wave v1 (3)" in line and "declare ports.sent = 3" in line


def test_two_blocks_of_the_user_that_disagree_are_both_named(tmp_path, capsys):
    line = _refused(tmp_path, capsys, _block("robot", WideRobot), _block("controller", HoldingPD))
    assert line == (
        f"wavebed: error: robot.block, controller.block: {HERE}:WideRobot sends 6 floats a tick "
        f"on the uplink (robot → controller), {HERE}:HoldingPD receives 3: make the robot "
        "side's ports.sent and the controller side's ports.received agree"
    )


@pytest.mark.parametrize(
    ("key", "cls", "says"),
    [
        ("controller", NoPorts, ["breaks the block contract, ports: NoPorts has no ports"]),
        ("controller", NoPorts, ["set self.ports = wavebed.core.ports.Ports(received=..."]),
        (
            "controller",
            ReturnsATuple,
            [
                "widths: tick 0: step returned a tuple, not an Output",
                "return wavebed.core.ports.Output(sent, signals): sent a float64 vector of "
                "ports.sent = 3 floats, signals a NamedTuple of ('v2', 'uc', 'yc', 'z2', 'xc')",
            ],
        ),
        (
            "controller",
            SendsAList,
            ["sent is list of shape (3,)", "np.asarray(sent, dtype=float)"],
        ),
        (
            "controller",
            SignalsAsADict,
            ["signals is a dict, not a NamedTuple", "whose fields are ports.signals' names"],
        ),
        (
            "controller",
            ReceivesTwiceAsMuch,
            [
                f"controller.block: {HERE}:ReceivesTwiceAsMuch.step raised at tick 0 under the "
                "block contract checker: ValueError: operands could not be broadcast",
                "it was given a Sample of 6 floats, fresh = False (ports.received)",
                "shows the traceback",
            ],
        ),
        (
            "robot",
            ShortQRobot,
            [
                f"robot.block: {HERE}:ShortQRobot breaks the block contract, widths: tick 0: "
                "signal q is ndarray of shape (2,), ports.signals says width 3",
                "return a float64 vector of 3",
            ],
        ),
    ],
    ids=lambda v: v.__name__ if isinstance(v, type) else None,
)
def test_a_wrong_block_is_one_line_saying_what_to_do(tmp_path, capsys, key, cls, says):
    line = _refused(tmp_path, capsys, _block(key, cls))
    assert line.startswith(f"wavebed: error: {key}.block: {HERE}:{cls.__name__}")
    for text in says:
        assert text in line


def test_a_controller_missing_what_the_analysis_reads_is_refused_before_it_runs(tmp_path, capsys):
    # was: the whole run, then a KeyError: 'xc' traceback in the analysis
    line = _refused(tmp_path, capsys, _block("controller", LogsOnlyWhatItSends))
    assert line == (
        f"wavebed: error: controller.block: {HERE}:LogsOnlyWhatItSends lacks signals the "
        "analysis reads: uc, yc, v2, xc (under architecture = 'scattering' a controller side "
        "logs uc, yc, v2, z2, xc); add them to ports.signals and to the signals it returns"
    )


def test_a_controller_naming_a_signal_as_the_robot_does_is_refused(tmp_path, capsys):
    # was: the whole run, then a KeyError: 'xc' traceback in the analysis
    line = _refused(tmp_path, capsys, _block("controller", NamesItsStateQ))
    assert line == (
        f"wavebed: error: controller.block: {HERE}:NamesItsStateQ names signals q as the robot "
        "side does: the two sides' signals are merged into one signals.npz; rename them"
    )


def test_a_robot_signal_of_the_wrong_width_for_the_analysis_is_refused(tmp_path, capsys):
    line = _refused(tmp_path, capsys, _block("robot", PerJointKineticEnergy))
    assert line.endswith(
        "declares signal kinetic_energy of width 3; the analysis reads it as a scalar "
        "(width 0): declare and return it so"
    )


def test_a_controller_class_named_as_the_robot_says_how_a_robot_side_is_built(tmp_path, capsys):
    line = _refused(tmp_path, capsys, _block("robot", HoldingPD))
    assert line.startswith(f"wavebed: error: robot.block: {HERE}:HoldingPD(...) failed: TypeError")
    assert line.endswith("(robot.block is built as Class(resolved, model))")


@pytest.mark.parametrize(
    "sets",
    [
        ('controller.block="examples.pd_wave:PDWaveController"',),
        ('robot.block="examples.friction_plant:FrictionRobotSide"', 'architecture="direct"'),
        ('controller.block="examples.pd_wave:PDWaveController"', 'reference.kind="step"'),
    ],
)
def test_the_shipped_examples_keep_what_the_analysis_reads(tmp_path, capsys, sets):
    argv = ["sim", "paper_fig6", "--set", "t_end=0.5", "--out", str(tmp_path / "o"), "--quiet"]
    for item in sets:
        argv += ["--set", item]
    assert main([*argv, "--no-figure"]) == 0, capsys.readouterr().err
