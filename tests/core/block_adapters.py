"""The blocks that are not side blocks, seen through SideBlock ports for the checker.

Each adapter only routes: the received vector into the real component's
inputs, its outputs into an Output. The wave ends take their two inputs as
one received vector (the wave first); the playout buffer and the link take
``fresh`` as "a sample was sent this tick" and hand out the Sample in use.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controller_side.wave_end import ControllerWaveEnd
from netem.link import Link
from netem.loopback import LoopbackChannel
from robot_side.wave_end import RobotWaveEnd
from wavebed.core.playout import PlayoutBuffer
from wavebed.core.ports import Output, Ports, Sample, signal_widths
from wavebed.core.scenario import Scenario


class RobotWaveEndSignals(NamedTuple):
    tau_s: np.ndarray


class RobotWaveEndBlock:
    """received [z1 | q̇] (2n) → sent v1 (n); signal τs. Memoryless: a stale tick
    computes as a fresh one (the robot side puts the loss policy around it)."""

    def __init__(self, b: float, n: int):
        self.end, self.n = RobotWaveEnd(b), n
        self.ports = Ports(2 * n, n, signal_widths(RobotWaveEndSignals._fields, n), wave=n)

    def step(self, tick: int, received: Sample) -> Output:
        n = self.n
        tau_s, v1 = self.end.step(received.value[:n], received.value[n:])
        return Output(v1, RobotWaveEndSignals(tau_s))

    def diverged(self, limit: float) -> bool:
        return False


class ControllerWaveEndSignals(NamedTuple):
    uc: np.ndarray
    yc: np.ndarray


class ControllerWaveEndBlock:
    """received [v2 | w] (2n) → sent z2 (n); signals uc, yc. Memoryless."""

    def __init__(self, b: float, K1: np.ndarray):
        self.end, self.n = ControllerWaveEnd(b, K1), K1.size
        names = ControllerWaveEndSignals._fields
        self.ports = Ports(2 * self.n, self.n, signal_widths(names, self.n), wave=self.n)

    def step(self, tick: int, received: Sample) -> Output:
        n = self.n
        uc, yc, z2 = self.end.step(received.value[:n], received.value[n:])
        return Output(z2, ControllerWaveEndSignals(uc, yc))

    def diverged(self, limit: float) -> bool:
        return False


class InUse(NamedTuple):
    """The Sample in use, as signals (floats)."""

    fresh: float
    unused_energy: float
    send_tick: float


def _in_use(sample: Sample) -> Output:
    signals = InUse(float(sample.fresh), sample.unused_energy, float(sample.send_tick))
    return Output(sample.value, signals)


def _receiver_ports(width: int, wave: int) -> Ports:
    return Ports(width, width, signal_widths(InUse._fields, 0, InUse._fields), wave=wave)


class PlayoutBlock:
    """A sample sent at tick k is pushed with release k + 1 + (k·7919 mod 4) (so
    samples reorder); out: the value in use and its Sample fields."""

    def __init__(self, width: int, wave: int):
        self.buffer = PlayoutBuffer(width, wave)
        self.ports = _receiver_ports(width, wave)

    def step(self, tick: int, received: Sample) -> Output:
        if received.fresh:
            self.buffer.push(tick + 1 + (tick * 7919) % 4, tick, received.value)
        return _in_use(self.buffer.take(tick))

    def diverged(self, limit: float) -> bool:
        return False


class LinkBlock:
    """The in-process channel: the scenario's T1 link (delay and impairments)
    into a playout buffer; a sample is sent on the ticks it is fresh."""

    def __init__(self, scenario: Scenario, width: int, wave: int):
        self.channel = LoopbackChannel(Link.for_channel(scenario, "T1"), width, wave)
        self.ports = _receiver_ports(width, wave)

    def step(self, tick: int, received: Sample) -> Output:
        if received.fresh:
            self.channel.send(tick, received.value)
        return _in_use(self.channel.receive(tick))

    def diverged(self, limit: float) -> bool:
        return False
