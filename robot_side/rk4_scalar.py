"""RK4 for a 3-joint robot in Python floats: the numpy stages' bits, a third of the cost.

:meth:`robot_side.plant.Plant._rk4` combines its stages with ~30 numpy
operations on 3-vectors, ~0.5 µs each, more than its 4 ABA calls (~3 µs
each). Here the same combinations are written joint by joint in Python
floats (~30 ns an operation): each is the same IEEE-754 operation on the same
operands in the same order as numpy's element-wise one, so the state has the
same bits (tests/robot_side/test_rk4_scalar.py compares the two;
docs/decisions/0002-compiled-tick.md). The ABA inputs go through three preallocated arrays.

It applies where ``pin.integrate(q, dv)`` is ``q + dv`` (joints whose
configuration is a plain vector: revolute and prismatic) and n = 3 (the
Omni of every paper scenario); :func:`fits` says whether a model qualifies.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

# Joints whose integrate is q + v, element by element (Pinocchio's vector-space joints).
VECTOR_JOINTS = frozenset(
    {
        "JointModelRX",
        "JointModelRY",
        "JointModelRZ",
        "JointModelRevoluteUnaligned",
        "JointModelPX",
        "JointModelPY",
        "JointModelPZ",
        "JointModelPrismaticUnaligned",
    }
)


def vector_joints(model: pin.Model) -> bool:
    """True when every joint of the model integrates as q + v (nq = nv)."""
    joints = [j.shortname() for j in model.joints][1:]  # the universe joint left out
    return model.nq == model.nv and all(name in VECTOR_JOINTS for name in joints)


def fits(model: pin.Model) -> bool:
    """True for a 3-joint model whose joints all integrate as q + v."""
    return model.nv == 3 and vector_joints(model)


class Rk4Scalar3:
    """``advance(q, v, tau, substeps)`` → (q, v): ``substeps`` RK4 steps of h
    under the held τ with damping Bn (q̈ = ABA(q, q̇, τ − Bn·q̇))."""

    def __init__(self, model: pin.Model, data: pin.Data, h: float, damping: float):
        self.model, self.data, self.h, self.damping = model, data, h, damping
        self._q, self._v, self._tau = np.zeros(3), np.zeros(3), np.zeros(3)

    def _acc(self, q0, q1, q2, v0, v1, v2, t0, t1, t2):
        """ABA at (q, v) under τ − Bn·v, as three floats."""
        qb, vb, tb, bn = self._q, self._v, self._tau, self.damping
        qb[0], qb[1], qb[2] = q0, q1, q2
        vb[0], vb[1], vb[2] = v0, v1, v2
        if bn:
            tb[0], tb[1], tb[2] = t0 - bn * v0, t1 - bn * v1, t2 - bn * v2
        else:
            tb[0], tb[1], tb[2] = t0, t1, t2
        return pin.aba(self.model, self.data, qb, vb, tb).tolist()

    def advance(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, substeps: int):
        h, acc = self.h, self._acc
        half, sixth = 0.5 * h, h / 6.0
        q0, q1, q2 = q.tolist()
        v0, v1, v2 = v.tolist()
        t0, t1, t2 = tau.tolist()
        for _ in range(substeps):
            a0, a1, a2 = acc(q0, q1, q2, v0, v1, v2, t0, t1, t2)
            # stage 2 at (q + h/2·v, v + h/2·a1): w = v2 of Plant._rk4
            w0, w1, w2 = v0 + half * a0, v1 + half * a1, v2 + half * a2
            b0, b1, b2 = acc(q0 + half * v0, q1 + half * v1, q2 + half * v2, w0, w1, w2, t0, t1, t2)
            # stage 3 at (q + h/2·w, v + h/2·a2): x = v3
            x0, x1, x2 = v0 + half * b0, v1 + half * b1, v2 + half * b2
            c0, c1, c2 = acc(q0 + half * w0, q1 + half * w1, q2 + half * w2, x0, x1, x2, t0, t1, t2)
            # stage 4 at (q + h·x, v + h·a3): y = v4
            y0, y1, y2 = v0 + h * c0, v1 + h * c1, v2 + h * c2
            d0, d1, d2 = acc(q0 + h * x0, q1 + h * x1, q2 + h * x2, y0, y1, y2, t0, t1, t2)
            q0, q1, q2 = (
                q0 + sixth * (v0 + 2.0 * (w0 + x0) + y0),
                q1 + sixth * (v1 + 2.0 * (w1 + x1) + y1),
                q2 + sixth * (v2 + 2.0 * (w2 + x2) + y2),
            )
            v0, v1, v2 = (
                v0 + sixth * (a0 + 2.0 * (b0 + c0) + d0),
                v1 + sixth * (a1 + 2.0 * (b1 + c1) + d1),
                v2 + sixth * (a2 + 2.0 * (b2 + c2) + d2),
            )
        return np.array((q0, q1, q2)), np.array((v0, v1, v2))
