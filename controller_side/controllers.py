"""The set-point controllers of the paper.

Both are written as y_c = K1·u_c + w, where w is the stiffness term; the
controller wave end solves the scattering equations against this form.
Gains are per joint (the paper's diag(...)), N·m·s/rad and N·m/rad.
The ``...3`` methods are the same for 3 joints in Python floats: the same
IEEE operations as numpy's element-wise ones, so the same bits
(docs/decisions/0002-compiled-tick.md).
"""

from __future__ import annotations

import numpy as np


class StateController:
    """Eq. (3): ẋc = uc, yc = K1·uc + K2·(xc − qd), forward Euler in xc.

    Ports: ``stiffness()`` → w = K2·(xc − qd) (N·m) from the state at tick k;
    ``advance(uc, dt)`` integrates xc over the period. State xc (rad).
    """

    def __init__(self, K1: np.ndarray, K2: np.ndarray, qd: np.ndarray, xc0: np.ndarray):
        self.K1, self.K2, self.qd = K1, K2, qd
        self.xc = np.array(xc0, dtype=float)
        self._K2 = K2.tolist()

    def stiffness(self) -> np.ndarray:
        return self.K2 * (self.xc - self.qd)

    def stiffness3(self) -> tuple[float, float, float]:
        """:meth:`stiffness` for 3 joints, in floats."""
        (x0, x1, x2), (r0, r1, r2), (k0, k1, k2) = self.xc.tolist(), self.qd.tolist(), self._K2
        return k0 * (x0 - r0), k1 * (x1 - r1), k2 * (x2 - r2)

    def advance(self, uc: np.ndarray, dt: float) -> None:
        self.xc = self.xc + uc * dt

    def advance3(self, uc, dt: float) -> None:
        """:meth:`advance` for 3 joints, ``uc`` 3 floats."""
        (x0, x1, x2), (u0, u1, u2) = self.xc.tolist(), uc
        self.xc = np.array((x0 + u0 * dt, x1 + u1 * dt, x2 + u2 * dt))


class PositionFeedbackController:
    """Eq. (24): yc = K1·uc + K2·(q(t − T1(t)) − qd); no state.

    Port: ``stiffness(q_delayed)`` → w = K2·(q(t − T1) − qd) (N·m).
    """

    def __init__(self, K1: np.ndarray, K2: np.ndarray, qd: np.ndarray):
        self.K1, self.K2, self.qd = K1, K2, qd
        self._K2 = K2.tolist()

    def stiffness(self, q_delayed: np.ndarray) -> np.ndarray:
        return self.K2 * (q_delayed - self.qd)

    def stiffness3(self, q_delayed) -> tuple[float, float, float]:
        """:meth:`stiffness` for 3 joints, ``q_delayed`` 3 floats."""
        (q0, q1, q2), (r0, r1, r2), (k0, k1, k2) = q_delayed, self.qd.tolist(), self._K2
        return k0 * (q0 - r0), k1 * (q1 - r1), k2 * (q2 - r2)
