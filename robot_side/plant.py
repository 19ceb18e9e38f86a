"""The robot plant: rigid-body dynamics with real gravity and natural damping.

    M(q)q̈ + C(q,q̇)q̇ + g(q) + Bn·q̇ = τ          (eq. (34) plus gravity)

τ is held constant over a control period dt (zero-order hold) and the state
is advanced by ``substeps`` steps of h = dt/substeps, q̈ from Pinocchio's
ABA with τ − Bn·q̇. Integrators:

- ``rk4`` (default): classical Runge-Kutta, 4 ABA calls a step; on the Omni
  falling freely from rest (no control, no damping) the largest energy error
  over 2 s at h = 1 ms is 1.6e-7 J, 1.9e-6 of the peak kinetic energy
  (0.084 J; tests/robot_side/test_plant_energy.py).
- ``semi_implicit_euler``: q̇ ← q̇ + q̈·h; q ← q ⊕ q̇·h, 1 ABA call, about
  1.6x faster per tick; first order, and on the same free fall at h = 1 ms
  it loses 0.023 J, 27 % of RK4's peak kinetic energy (31 % of its own,
  0.073 J) (fine for a well-damped closed loop, wrong for free motion).

RK4 on a 3-joint robot whose joints all integrate as q + v (revolute and
prismatic: the Omni) runs in :mod:`robot_side.rk4_scalar` (Python floats,
the same IEEE operations in the same order, so the same bits, at a third of
the cost: docs/decisions/0002-compiled-tick.md); other robots use the numpy stages below.

Ports: in τ (N·m, per joint); state q (rad), v = q̇ (rad/s). ``step``
rebinds q and v to new arrays, so a caller may keep the old ones.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robot_side.rk4_scalar import Rk4Scalar3, fits
from wavebed.core.scenario import INTEGRATORS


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
        integrator: str = "rk4",
    ):
        self.model, self.data = model, model.createData()
        self.energy_data = model.createData()  # the energies never touch the dynamics' Data
        self.h = dt / substeps
        self.substeps = substeps
        self.damping = damping
        self.q = np.array(q0, dtype=float)
        self.v = np.array(v0, dtype=float)
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator {integrator!r}: expected one of {INTEGRATORS}")
        self.integrator = integrator
        self._advance = self._rk4 if integrator == "rk4" else self._semi_implicit
        # the float RK4 computes Plant.acceleration's ABA itself: a subclass that
        # changes the acceleration (a plant of your own, e.g. with friction) keeps numpy's
        own_dynamics = type(self).acceleration is not Plant.acceleration
        self._scalar = (
            Rk4Scalar3(model, self.data, self.h, damping)
            if integrator == "rk4" and fits(model) and not own_dynamics
            else None
        )

    def step(self, tau: np.ndarray) -> None:
        """Advance q, v by one control period under the held torque ``tau``."""
        if self._scalar is not None:
            self.q, self.v = self._scalar.advance(self.q, self.v, tau, self.substeps)
            return
        q, v, advance = self.q, self.v, self._advance
        for _ in range(self.substeps):
            q, v = advance(q, v, tau)
        self.q, self.v = q, v

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = ABA(q, q̇, τ − Bn·q̇), rad/s²."""
        bn = self.damping
        return pin.aba(self.model, self.data, q, v, tau - bn * v if bn else tau)

    def _semi_implicit(self, q, v, tau):
        v = v + self.acceleration(q, v, tau) * self.h
        return pin.integrate(self.model, q, v * self.h), v

    def _rk4(self, q, v, tau):
        h, half, acc, model = self.h, 0.5 * self.h, self.acceleration, self.model
        a1 = acc(q, v, tau)
        v2 = v + half * a1
        a2 = acc(pin.integrate(model, q, half * v), v2, tau)
        v3 = v + half * a2
        a3 = acc(pin.integrate(model, q, half * v2), v3, tau)
        v4 = v + h * a3
        a4 = acc(pin.integrate(model, q, h * v3), v4, tau)
        sixth = h / 6.0
        q_next = pin.integrate(model, q, sixth * (v + 2.0 * (v2 + v3) + v4))
        return q_next, v + sixth * (a1 + 2.0 * (a2 + a3) + a4)

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """½ q̇ᵀM(q)q̇, J."""
        return float(pin.computeKineticEnergy(self.model, self.energy_data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy, J (zero at the model's origin heights)."""
        return float(pin.computePotentialEnergy(self.model, self.energy_data, q))
