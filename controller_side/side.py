"""The controller side as one block, for the four architectures.

- ``scattering`` (Thm 1) and ``scattering_gains`` (Thm 2): controller (3)
  behind the wave end; v2 = d1·v1(t − T1) (d1 = 1 for Thm 1).
- ``position_feedback`` (Thm 3 / Cor. 1): controller (24) behind the wave
  end, with the q(t − T1) that rides in the uplink.
- ``direct``: controller (3) fed uc = q̇(t − T1); it sends yc itself.

A tick without a new uplink sample uses the controller's loss policy for the
wave part v2 (wavebed/loss.py); the q(t − T1) of position feedback is held.
"""

from __future__ import annotations

import numpy as np

from controller_side.controllers import PositionFeedbackController, StateController
from controller_side.wave_end import ControllerWaveEnd
from wavebed.core.loss import Reconstructor
from wavebed.core.scenario import Scenario, joint_vector


class ControllerSide:
    """Ports: in ``uplink`` (received vector); out ``downlink`` (sent vector).

    After ``step(k, ...)``, ``signals`` holds the tick-k values named in
    ``signal_names``: v2, uc, yc, z2, then xc (state controllers, the value
    at t_k) or q_fb (the received q(t − T1), position feedback).
    """

    def __init__(self, scenario: Scenario, n: int):
        c = scenario.controller
        self.n, self.dt = n, scenario.dt
        self.architecture = scenario.architecture
        K1 = joint_vector(_tuple(c.K1), n, "controller.K1")
        K2 = joint_vector(_tuple(c.K2), n, "controller.K2")
        qd = joint_vector(c.qd, n, "controller.qd")
        xc0 = joint_vector(c.xc0 or scenario.robot.q0, n, "controller.xc0")
        self.d1 = c.d1 if scenario.architecture == "scattering_gains" else 1.0
        self.feedback = scenario.architecture == "position_feedback"
        self.state = StateController(K1, K2, qd, xc0)
        self.position = PositionFeedbackController(K1, K2, qd)
        self.wave = ControllerWaveEnd(c.b, K1)
        self.loss = Reconstructor(c.loss_policy)
        self.received_any = False
        self.signal_names = ("v2", "uc", "yc", "z2", "q_fb" if self.feedback else "xc")
        zero = np.zeros(n)
        self.signals: tuple[np.ndarray, ...] = (zero,) * 4 + (self.state.xc,)

    def widths(self) -> dict[str, int]:
        return dict.fromkeys(self.signal_names, self.n)

    def step(
        self, tick: int, uplink: np.ndarray, fresh: bool = True, unused_energy: float = 0.0
    ) -> np.ndarray:
        """Controller output at tick k from the uplink sample in use.

        ``fresh``: the uplink sample is new this tick (else: loss policy on v2);
        ``unused_energy``: ½|v1|² of samples delivered this tick but superseded.
        """
        self.loss.feed(self.d1 * self.d1 * unused_energy)  # v2 = d1·v1, (21)
        n = self.n
        if self.architecture == "direct":
            return self._direct(uplink)
        self.received_any |= fresh
        v2 = uplink[:n] * self.d1 if self.d1 != 1.0 else uplink[:n]  # v2 = d1·v1(t − T1), (21)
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
            self.signals = (v2, uc, yc, z2, q_fb)
        else:
            self.state.advance(uc, self.dt)
            self.signals = (v2, uc, yc, z2, xc)
        return z2

    def _direct(self, uplink: np.ndarray) -> np.ndarray:
        """uc = q̇(t − T1); yc = K1·uc + K2(xc − qd), sent as is (Sec. III)."""
        state, xc, uc = self.state, self.state.xc, uplink
        yc = state.K1 * uc + state.stiffness()
        state.advance(uc, self.dt)
        self.signals = (np.zeros(self.n), uc, yc, np.zeros(self.n), xc)
        return yc


def _tuple(gain: float | tuple[float, ...]) -> tuple[float, ...]:
    return gain if isinstance(gain, tuple) else (gain,)
