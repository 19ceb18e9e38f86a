"""The controller side's tick, compiled: the arithmetic of
:class:`controller_side.side.ControllerSide`.

:func:`tick`: v2 = d1·v1(t − T1) (21); w = K2·(xc − qd) (3) or K2·(q(t − T1) − qd)
(24); the loss policy on a stale tick; from (4) with yc = K1·uc + w:
uc = (√(2b)·v2 − w)/(K1 + b), yc = K1·uc + w, z2 = (yc − b·uc)/√(2b); then ẋc = uc
(forward Euler). ``direct``: uc = q̇(t − T1), yc = K1·uc + K2·(xc − qd), sent as is.
``@njit(cache=True)``, no fastmath. ControllerSide calls it from Python (the
split nodes, the Python loop), and the in-process compiled loop
(wavebed/native/loop.py) from compiled code: one implementation.

Config: ``ints`` (architecture, loss policy), ``floats`` (d1, b, √(2b), dt s), the
gains K1, K2, 1/(K1 + b) and the set point qd (rad). State: ``budget`` (1 float),
``flags`` (received any, 0/1), xc (rad).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from controller_side.controllers import advance, stiffness
from wavebed.core.loss import feed, reconstruct
from wavebed.core.scattering import affine_end

ARCHITECTURES = ("direct", "scattering", "scattering_gains", "position_feedback")
DIRECT, FEEDBACK = 0, 3
ARCH, LOSS = 0, 1
D1, B, ROOT, DT = 0, 1, 2, 3
RECEIVED_ANY = 0


@njit(cache=True)
def tick(ints, floats, K1, K2, inv_gain, qd, budget, flags, xc, received, fresh, unused_energy):
    """One tick: (sent, v2, uc, yc, z2, the last signal (xc at t_k, or q(t − T1) for
    position feedback), xc at t_{k+1})."""
    n = K1.shape[0]
    d1 = floats[D1]
    feed(budget, d1 * d1 * unused_energy)  # v2 = d1·v1, (21)
    if ints[ARCH] == DIRECT:  # uc = q̇(t − T1); yc = K1·uc + K2(xc − qd) (Sec. III)
        uc = received[:n].copy()
        yc = K1 * uc + stiffness(K2, xc, qd)
        return yc, np.zeros(n), uc, yc, np.zeros(n), xc, advance(xc, uc, floats[DT])
    if fresh:
        flags[RECEIVED_ANY] = 1
    v2 = received[:n] * d1 if d1 != 1.0 else received[:n].copy()  # (21)
    feedback = ints[ARCH] == FEEDBACK
    last = received[n:].copy() if feedback else xc
    w = stiffness(K2, last, qd)  # (24) or (3)
    root, b = floats[ROOT], floats[B]
    uc, yc, z2 = np.empty(n), np.empty(n), np.empty(n)
    if not fresh and flags[RECEIVED_ANY] == 1:
        out_zero, out_held = np.empty(n), np.empty(n)
        affine_end(root, b, np.zeros(n), w, K1, inv_gain, uc, yc, out_zero)
        affine_end(root, b, v2, w, K1, inv_gain, uc, yc, out_held)
        reconstruct(ints[LOSS], budget, v2.copy(), out_zero, out_held, v2)
    affine_end(root, b, v2, w, K1, inv_gain, uc, yc, z2)
    return z2, v2, uc, yc, z2, last, xc if feedback else advance(xc, uc, floats[DT])


@njit(cache=True)
def step(ints, floats, K1, K2, inv_gain, qd, budget, flags, xc, received, fresh, unused_energy):
    """:func:`tick` for a Python caller: xc advanced in place, and one new (6, n) array
    of rows sent, v2, uc, yc, the last signal, z2 (a caller unpacks its rows: one array
    boxed, not six)."""
    out = tick(ints, floats, K1, K2, inv_gain, qd, budget, flags, xc, received, fresh,
               unused_energy)  # fmt: skip
    sent, v2, uc, yc, z2, last, xc_next = out
    rows = np.empty((6, K1.shape[0]))
    rows[0], rows[1], rows[2], rows[3], rows[4], rows[5] = sent, v2, uc, yc, last, z2
    xc[:] = xc_next
    return rows
