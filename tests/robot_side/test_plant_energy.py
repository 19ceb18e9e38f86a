"""The plant alone: rigid-body dynamics with real gravity, both integrators."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from robot_side.gravity import ExactGravity
from robot_side.plant import Plant
from robot_side.robots import load_model

DT = 0.001
FALL_S = 2.0  # the Omni falls from the paper's q(0) = 0 and swings chaotically


@functools.cache
def _energy_error_of_fall(substeps: int, integrator: str = "rk4") -> tuple[float, float]:
    """(max |E(t) − E(0)|, max kinetic energy) over the fall, J; τ ≡ 0, Bn = 0."""
    model = load_model("omni")
    plant = Plant(model, DT, substeps, 0.0, np.zeros(3), np.zeros(3), integrator)
    e0 = plant.kinetic_energy(plant.q, plant.v) + plant.potential_energy(plant.q)
    worst = peak_kinetic = 0.0
    zero = np.zeros(3)
    for _ in range(int(FALL_S / DT)):
        plant.step(zero)
        kinetic = plant.kinetic_energy(plant.q, plant.v)
        peak_kinetic = max(peak_kinetic, kinetic)
        worst = max(worst, abs(kinetic + plant.potential_energy(plant.q) - e0))
    return worst, peak_kinetic


def test_uncontrolled_undamped_plant_conserves_total_energy_at_the_default_step():
    # No control, no damping, no compensation: gravity alone drives the arm
    # through ~0.08 J of kinetic energy and up to 30 rad/s. With the default
    # integrator (rk4) and step (1 substep, h = 1 ms) the measured max
    # |E − E(0)| over 2 s is 1.6e-7 J = 1.9e-6 of the peak kinetic energy.
    # Tolerance: 1e-5 of the peak kinetic energy.
    error, peak = _energy_error_of_fall(substeps=1)
    assert peak > 0.05  # the arm really fell (measured 0.084 J)
    assert error <= 1e-5 * peak


def test_rk4_energy_error_shrinks_at_fourth_order():
    # measured max |E − E(0)|: 1.6e-7 J (h = 1 ms), 6.5e-9 J (0.5 ms): ratio 25;
    # a 4th-order method gives 2^4 = 16 asymptotically. Accept 10 to 40.
    coarse, _ = _energy_error_of_fall(substeps=1)
    fine, _ = _energy_error_of_fall(substeps=2)
    assert 10 <= coarse / fine <= 40


def test_semi_implicit_euler_energy_error_is_first_order_in_the_step():
    # Semi-implicit Euler with a configuration-dependent M(q) is not symplectic:
    # its energy error is a first-order drift. Measured max |E − E(0)|:
    # 1.87e-3 J (16 substeps), 9.6e-4 J (32): ratio 1.95; first order gives 2.
    coarse, _ = _energy_error_of_fall(16, "semi_implicit_euler")
    fine, _ = _energy_error_of_fall(32, "semi_implicit_euler")
    assert 1.6 <= coarse / fine <= 2.4
    assert fine <= 0.02 * _energy_error_of_fall(32, "semi_implicit_euler")[1]


def test_damping_only_removes_energy():
    # M q̈ + C q̇ + g + Bn q̇ = 0 (34, τ = 0, gravity uncompensated): dE/dt = −Bn|q̇|².
    # Bn = 0.12 N·m·s/rad (paper_fig8) dissipates far more than the integrator
    # drifts: measured, E falls by at least 2.4e-5 J every tick, 0.041 J in 1 s.
    plant = Plant(load_model("omni"), DT, 8, 0.12, np.zeros(3), np.array([2.0, 0.0, 0.0]))
    energies = []
    for _ in range(1000):
        plant.step(np.zeros(3))
        energies.append(plant.kinetic_energy(plant.q, plant.v) + plant.potential_energy(plant.q))
    assert np.all(np.diff(energies) < 0)
    assert energies[-1] < energies[0] - 0.01


def test_plant_step_holds_tau_over_the_period_and_keeps_caller_arrays():
    # with gravity exactly compensated the Omni stays put; step rebinds q and v
    model = load_model("omni")
    plant = Plant(model, DT, 1, 0.0, np.array([0.1, 0.2, 0.3]), np.zeros(3))
    q_before = plant.q
    g = ExactGravity(model)
    for _ in range(500):
        plant.step(g(plant.q).copy())
    np.testing.assert_array_equal(q_before, [0.1, 0.2, 0.3])
    # exact compensation: only rounding moves it (measured 0 rad)
    np.testing.assert_allclose(plant.q, [0.1, 0.2, 0.3], atol=1e-12)
    assert plant.kinetic_energy(plant.q, plant.v) == pytest.approx(0.0, abs=1e-20)
