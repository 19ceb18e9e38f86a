"""The set-point controllers of the paper.

Both are written as y_c = K1·u_c + w, where w is the stiffness term; the
controller wave end solves the scattering equations against this form.
Gains are per joint (the paper's diag(...)), N·m·s/rad and N·m/rad.
The arithmetic is compiled (``@njit(cache=True)``, no fastmath):
:func:`stiffness` and :func:`advance`, which the controller tick
(controller_side/tick.py) calls from compiled code and the classes below from Python.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def stiffness(K2, x, qd):
    """w = K2·(x − qd) (N·m): x = xc for (3), the received q(t − T1) for (24) (rad)."""
    return K2 * (x - qd)


@njit(cache=True)
def advance(xc, uc, dt):
    """xc + uc·dt: forward Euler of ẋc = uc over one period dt (s) (3)."""
    return xc + uc * dt


class StateController:
    """Eq. (3): ẋc = uc, yc = K1·uc + K2·(xc − qd), forward Euler in xc.

    Ports: ``stiffness()`` → w = K2·(xc − qd) (N·m) from the state at tick k;
    ``advance(uc, dt)`` integrates xc over the period. State xc (rad).
    """

    def __init__(self, K1: np.ndarray, K2: np.ndarray, qd: np.ndarray, xc0: np.ndarray):
        self.K1, self.K2 = K1, np.ascontiguousarray(K2, dtype=float)
        self.qd = np.ascontiguousarray(qd, dtype=float)
        self.xc = np.array(xc0, dtype=float)

    def stiffness(self) -> np.ndarray:
        return stiffness(self.K2, self.xc, self.qd)

    def advance(self, uc: np.ndarray, dt: float) -> None:
        self.xc = advance(self.xc, uc, dt)


class PositionFeedbackController:
    """Eq. (24): yc = K1·uc + K2·(q(t − T1(t)) − qd); no state.

    Port: ``stiffness(q_delayed)`` → w = K2·(q(t − T1) − qd) (N·m).
    """

    def __init__(self, K1: np.ndarray, K2: np.ndarray, qd: np.ndarray):
        self.K1, self.K2, self.qd = K1, K2, qd

    def stiffness(self, q_delayed: np.ndarray) -> np.ndarray:
        return stiffness(self.K2, q_delayed, self.qd)
