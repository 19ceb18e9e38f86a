"""The controller side as one block, for the four architectures.

- ``scattering`` (Thm 1) and ``scattering_gains`` (Thm 2): controller (3)
  behind the wave end; v2 = d1·v1(t − T1) (d1 = 1 for Thm 1).
- ``position_feedback`` (Thm 3 / Cor. 1): controller (24) behind the wave
  end, with the q(t − T1) that rides in the uplink.
- ``direct``: controller (3) fed uc = q̇(t − T1); it sends yc itself.
"""

from __future__ import annotations

import numpy as np

from controller_side.controllers import PositionFeedbackController, StateController
from controller_side.wave_end import ControllerWaveEnd
from wavebed.config import Scenario, joint_vector


class ControllerSide:
    """Ports: in ``uplink`` (received vector); out ``downlink`` (sent vector).

    Signals (tick-k values, updated in place): v2, uc, yc, z2, and xc (state
    controllers) or q_fb (the received q(t − T1), position feedback).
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
        self.v2, self.q_fb, self.xc = np.zeros(n), np.zeros(n), self.state.xc.copy()
        self.downlink = np.zeros(n)

    def signals(self) -> dict[str, np.ndarray]:
        names = {"v2": self.v2, "uc": self.wave.uc, "yc": self.wave.yc, "z2": self.wave.z2}
        if self.feedback:
            names["q_fb"] = self.q_fb
        else:
            names["xc"] = self.xc
        return names

    def step(self, tick: int, uplink: np.ndarray) -> np.ndarray:
        """Controller output at tick k from the uplink sample in use."""
        n, wave = self.n, self.wave
        if self.architecture == "direct":
            return self._direct(uplink)
        np.multiply(uplink[:n], self.d1, out=self.v2)  # v2 = d1·v1(t − T1), (21)
        if self.feedback:
            np.copyto(self.q_fb, uplink[n:])
            wave.step(self.v2, self.position.stiffness(self.q_fb))
        else:
            np.copyto(self.xc, self.state.xc)
            wave.step(self.v2, self.state.stiffness())
            self.state.advance(wave.uc, self.dt)
        np.copyto(self.downlink, wave.z2)
        return self.downlink

    def _direct(self, uplink: np.ndarray) -> np.ndarray:
        """uc = q̇(t − T1); yc = K1·uc + K2(xc − qd), sent as is (Sec. III)."""
        wave, state = self.wave, self.state
        np.copyto(self.xc, state.xc)
        np.copyto(wave.uc, uplink)
        np.multiply(wave.uc, state.K1, out=wave.yc)
        wave.yc += state.stiffness()
        state.advance(wave.uc, self.dt)
        np.copyto(self.downlink, wave.yc)
        return self.downlink


def _tuple(gain: float | tuple[float, ...]) -> tuple[float, ...]:
    return gain if isinstance(gain, tuple) else (gain,)
