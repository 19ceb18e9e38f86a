"""The controller side as one block, for the four architectures.

- ``scattering`` (Thm 1) and ``scattering_gains`` (Thm 2): controller (3)
  behind the wave end; v2 = d1·v1(t − T1) (d1 = 1 for Thm 1).
- ``position_feedback`` (Thm 3 / Cor. 1): controller (24) behind the wave
  end, with the q(t − T1) that rides in the uplink.
- ``direct``: controller (3) fed uc = q̇(t − T1); it sends yc itself.

A tick without a new uplink sample uses the controller's loss policy for the
wave part v2 (wavebed/core/loss.py); the q(t − T1) of position feedback is held.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controller_side.controllers import PositionFeedbackController, StateController
from controller_side.wave_end import ControllerWaveEnd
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
        self.received_any = False
        # the Python-float path (_step3), docs/decisions/0002-compiled-tick.md
        self.floats3 = n == 3
        kind = FeedbackControllerSignals if self.feedback else ControllerSignals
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
            zero, zero, zero, zero, self.state.xc
        )

    def step(self, tick: int, received: Sample) -> Output:
        """Controller output at tick k from the uplink sample in use.

        A stale ``received`` (not fresh) takes the loss policy on v2; its
        ``unused_energy`` (½|v1|² superseded unused) feeds the passive hold.
        """
        uplink, fresh = received.value, received.fresh
        self.loss.feed(self.d1 * self.d1 * received.unused_energy)  # v2 = d1·v1, (21)
        n = self.n
        if self.architecture == "direct":
            return self._direct(uplink)
        self.received_any |= fresh
        v2 = uplink[:n] * self.d1 if self.d1 != 1.0 else uplink[:n]  # v2 = d1·v1(t − T1), (21)
        if self.floats3:
            return self._step3(uplink, v2, fresh)
        if self.feedback:
            q_fb = uplink[n:]
            w = self.position.stiffness(q_fb)
        else:
            xc = self.state.xc
            w = self.state.stiffness()
        if not fresh and self.received_any:
            v2 = self.loss.wave(v2, lambda v: self.wave.step(v, w)[2])
        uc, yc, z2 = self.wave.step(v2, w)
        if self.feedback:
            self.signals = FeedbackControllerSignals(v2, uc, yc, z2, q_fb)
        else:
            self.state.advance(uc, self.dt)
            self.signals = ControllerSignals(v2, uc, yc, z2, xc)
        return Output(z2, self.signals)

    def _step3(self, uplink: np.ndarray, v2: np.ndarray, fresh: bool) -> Output:
        """:meth:`step` after v2 for 3 joints, in Python floats: the same
        operations on the same operands as the numpy path, so the same bits."""
        if self.feedback:
            q_fb = uplink[3:]
            w = self.position.stiffness3(q_fb.tolist())
        else:
            xc = self.state.xc
            w = self.state.stiffness3()
        if not fresh and self.received_any:
            w_array = np.array(w)
            v2 = self.loss.wave(v2, lambda v: self.wave.step(v, w_array)[2])
        uc, yc, z2 = self.wave.step3(v2.tolist(), w)
        sent = np.array(z2)
        if self.feedback:
            self.signals = FeedbackControllerSignals(v2, np.array(uc), np.array(yc), sent, q_fb)
        else:
            self.state.advance3(uc, self.dt)
            self.signals = ControllerSignals(v2, np.array(uc), np.array(yc), sent, xc)
        return Output(sent, self.signals)

    def _direct(self, uplink: np.ndarray) -> Output:
        """uc = q̇(t − T1); yc = K1·uc + K2(xc − qd), sent as is (Sec. III)."""
        state, xc, uc = self.state, self.state.xc, uplink
        yc = state.K1 * uc + state.stiffness()
        state.advance(uc, self.dt)
        self.signals = ControllerSignals(np.zeros(self.n), uc, yc, np.zeros(self.n), xc)
        return Output(yc, self.signals)

    def set_qd(self, qd: np.ndarray) -> None:
        """Follow q_d(t): the set point of (3)/(24) from this tick on (rad; core/reference.py)."""
        self.state.qd = self.position.qd = qd

    def diverged(self, limit: float) -> bool:
        """False: the controller has no plant (the robot side watches |q|)."""
        return False
