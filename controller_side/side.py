"""The controller side as one block, for the four architectures.

- ``scattering`` (Thm 1) and ``scattering_gains`` (Thm 2): controller (3)
  behind the wave end; v2 = d1·v1(t − T1) (d1 = 1 for Thm 1).
- ``position_feedback`` (Thm 3 / Cor. 1): controller (24) behind the wave
  end, with the q(t − T1) that rides in the uplink.
- ``direct``: controller (3) fed uc = q̇(t − T1); it sends yc itself.

A tick without a new uplink sample uses the controller's loss policy for the
wave part v2 (wavebed/core/loss.py); the q(t − T1) of position feedback is held.

The arithmetic is controller_side/tick.py's, compiled; this class holds the
config and the state (xc, the loss policy's budget) and calls it once a tick.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controller_side import tick as compiled
from controller_side.controllers import PositionFeedbackController, StateController
from controller_side.wave_end import ControllerWaveEnd
from wavebed.core.compiled import announce
from wavebed.core.loss import LossPolicy
from wavebed.core.messages import downlink_width, uplink_width, wave_width
from wavebed.core.ports import Output, Ports, Sample, signal_widths
from wavebed.core.resolved import ResolvedScenario


class ControllerSignals(NamedTuple):
    """The state controllers' signals at tick k (direct, scattering,
    scattering_gains): the waves v2 (in) and z2 (out), uc (rad/s), yc (N·m)
    and the controller state xc (rad) at t_k."""

    v2: np.ndarray
    uc: np.ndarray
    yc: np.ndarray
    z2: np.ndarray
    xc: np.ndarray


class FeedbackControllerSignals(NamedTuple):
    """Position feedback's signals at tick k: v2, uc, yc, z2 as
    :class:`ControllerSignals`, and q_fb, the received q(t − T1) (rad)."""

    v2: np.ndarray
    uc: np.ndarray
    yc: np.ndarray
    z2: np.ndarray
    q_fb: np.ndarray


class ControllerSide:
    """The controller side block (a SideBlock, wavebed/core/ports.py).

        received: uplink (n, or 2n) ──► [ ControllerSide ] ──► sent: downlink (n)
                                               └──► signals: ControllerSignals

    received: v1(t − T1), then q(t − T1) for position feedback, or q̇(t − T1)
    for direct. sent: z2, or yc for direct. Each tick: v2 = d1·v1(t − T1)
    (21); w = K2·(xc − qd) (3) or K2·(q(t − T1) − qd) (24); from (4) with
    yc = K1·uc + w: uc = (√(2b)·v2 − w)/(K1 + b), z2 = (yc − b·uc)/√(2b);
    then ẋc = uc (forward Euler). Signals: :class:`ControllerSignals`, or
    :class:`FeedbackControllerSignals` for position feedback.
    """

    def __init__(self, resolved: ResolvedScenario):
        scenario, c, n = resolved.scenario, resolved.scenario.controller, resolved.n
        arch = scenario.architecture
        self.n, self.dt = n, scenario.dt
        self.architecture = arch
        K1, K2, qd = resolved.K1, resolved.K2, resolved.qd
        self.d1 = c.d1 if arch == "scattering_gains" else 1.0
        self.feedback = arch == "position_feedback"
        self.state = StateController(K1, K2, qd, resolved.xc0)
        self.position = PositionFeedbackController(K1, K2, qd)
        self.wave = ControllerWaveEnd(c.b, K1)
        self.loss = LossPolicy(c.loss_policy)
        self.flags = np.zeros(1, dtype=np.int64)  # received any
        self.ints = np.array([compiled.ARCHITECTURES.index(arch), self.loss.code], dtype=np.int64)
        impedance = self.wave.impedance
        self.floats = np.array([self.d1, impedance.b, impedance.root, self.dt], dtype=float)
        # the compiled tick's arguments: config, and the state it changes in place (xc too)
        self._fixed = (self.ints, self.floats, self.wave.K1, self.state.K2, self.wave.inv_gain)
        self._state = (self.loss.state, self.flags, self.state.xc)
        kind = self.kind = FeedbackControllerSignals if self.feedback else ControllerSignals
        self.direct = arch == "direct"
        waves = wave_width(arch, n)
        self.ports = Ports(
            received=uplink_width(arch, n),
            sent=downlink_width(arch, n),
            signals=signal_widths(kind._fields, n),
            wave=waves,
            loss_policy=c.loss_policy if waves else "hold",
        )
        zero = np.zeros(n)
        self.signals: ControllerSignals | FeedbackControllerSignals = kind(
            zero, zero, zero, zero, self.state.xc.copy()
        )
        self._load()

    def _load(self) -> None:
        """Compile or load the compiled tick now, not on the first tick (one tick on
        copies of the state)."""
        announce(compiled.step)
        state, wave = self.state, self.wave
        compiled.step(
            self.ints, self.floats, wave.K1, state.K2, wave.inv_gain, state.qd,
            self.loss.state.copy(), self.flags.copy(), state.xc.copy(),
            np.zeros(self.ports.received), False, 0.0,
        )  # fmt: skip

    def step(self, tick: int, received: Sample) -> Output:
        """Controller output at tick k from the uplink sample in use
        (controller_side.tick.tick).

        A stale ``received`` (not fresh) takes the loss policy on v2; its
        ``unused_energy`` (½|v1|² superseded unused) feeds the passive hold.
        """
        sent, v2, uc, yc, last, z2 = compiled.step(
            *self._fixed, self.state.qd, *self._state, received.value, bool(received.fresh),
            float(received.unused_energy),
        )  # fmt: skip
        self.signals = self.kind(v2, uc, yc, z2, last)
        return Output(sent, self.signals)

    @property
    def received_any(self) -> bool:
        return bool(self.flags[0])

    def set_qd(self, qd: np.ndarray) -> None:
        """Follow q_d(t): the set point of (3)/(24) from this tick on (rad; core/reference.py)."""
        self.state.qd = self.position.qd = np.ascontiguousarray(qd, dtype=float)

    def diverged(self, limit: float) -> bool:
        """False: the controller has no plant (the robot side watches |q|)."""
        return False
