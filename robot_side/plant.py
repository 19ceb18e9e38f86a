"""The robot plant: rigid-body dynamics with real gravity and natural damping.

    M(q)q̈ + C(q,q̇)q̇ + g(q) + Bn·q̇ = τ          (eq. (34) plus gravity)

τ is held constant over a control period dt (zero-order hold) and the state
is advanced by ``substeps`` semi-implicit Euler steps of h = dt/substeps:
a = ABA(q, q̇, τ − Bn·q̇); q̇ ← q̇ + a·h; q ← q ⊕ q̇·h.
Ports: in τ (N·m, per joint); state q (rad), v = q̇ (rad/s). ``step``
rebinds q and v to new arrays, so a caller may keep the old ones.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


class Plant:
    """One Pinocchio ``Model`` and ``Data``; ``step(tau)`` advances one period."""

    def __init__(
        self,
        model: pin.Model,
        dt: float,
        substeps: int,
        damping: float,
        q0: np.ndarray,
        v0: np.ndarray,
    ):
        self.model, self.data = model, model.createData()
        self.h = dt / substeps
        self.substeps = substeps
        self.damping = damping
        self.q = np.array(q0, dtype=float)
        self.v = np.array(v0, dtype=float)

    def step(self, tau: np.ndarray) -> None:
        """Advance q, v by one control period under the held torque ``tau``."""
        model, data, h, bn = self.model, self.data, self.h, self.damping
        q, v = self.q, self.v
        for _ in range(self.substeps):
            a = pin.aba(model, data, q, v, tau - bn * v if bn else tau)
            v = v + a * h
            q = pin.integrate(model, q, v * h)
        self.q, self.v = q, v

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """½ q̇ᵀM(q)q̇, J."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy, J (zero at the model's origin heights)."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))
