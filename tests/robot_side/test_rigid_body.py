"""The numba rigid-body algorithms agree with Pinocchio on every robot the project loads.

Each result is within 1e-12·(1 + |Pinocchio's|) of Pinocchio's, elementwise, at
seeded random states; how many are bit-identical is the bench's to report
(bench/dynamics_speed.py), not a claim of these tests.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robot_side.rigid_body import RigidBody, arrays_of
from robot_side.robots import load_model, robot_names, urdf_path
from wavebed.core.schema import ScenarioError

STATES = 20
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def _close(ours, theirs) -> None:
    """Within 1e-12·(1 + |theirs|); where Pinocchio's is not finite (a massless
    chain: M(q) singular, romeo's fingers), ours is the same inf or nan."""
    ours, theirs = np.atleast_1d(ours), np.atleast_1d(theirs)
    assert ours.shape == theirs.shape
    finite = np.isfinite(theirs)
    np.testing.assert_array_equal(ours[~finite], theirs[~finite])
    gap = np.abs(ours[finite] - theirs[finite])
    assert np.all(gap <= 1e-12 * (1 + np.abs(theirs[finite]))), (ours, theirs)


def _states(model: pin.Model, seed: int):
    rng = np.random.default_rng(seed)
    lower = np.maximum(model.lowerPositionLimit, -np.pi)
    upper = np.minimum(model.upperPositionLimit, np.pi)
    for _ in range(STATES):
        q = rng.uniform(lower, upper)
        yield q, rng.uniform(-3, 3, model.nv), rng.uniform(-10, 10, model.nv)


def _agrees_with_pinocchio(model: pin.Model, seed: int) -> None:
    data, body = model.createData(), RigidBody(model)
    for q, v, tau in _states(model, seed):
        _close(body.aba(q, v, tau), pin.aba(model, data, q, v, tau))
        _close(body.gravity(q), pin.computeGeneralizedGravity(model, data, q))
        _close(body.kinetic_energy(q, v), pin.computeKineticEnergy(model, data, q, v))
        _close(body.potential_energy(q), pin.computePotentialEnergy(model, data, q))
        _close(body.mass_matrix(q), pin.crba(model, data, q))


@pytest.mark.parametrize("name", sorted(set(robot_names())))
def test_aba_gravity_energies_and_mass_matrix_match_pinocchio(name):
    try:
        model = load_model(name)
    except ScenarioError as err:  # a URDF the project itself refuses (not a robot it loads)
        pytest.skip(str(err))
    _agrees_with_pinocchio(model, seed=len(name))


def test_panda_with_locked_fingers_matches_pinocchio():
    _agrees_with_pinocchio(load_model("panda", PANDA_FINGERS), seed=7)


def test_armature_enters_aba_kinetic_energy_and_mass_matrix_as_in_pinocchio():
    model = load_model("ur5")
    model.armature = np.linspace(0.01, 0.06, model.nv)
    _agrees_with_pinocchio(model, seed=5)


def test_aba_inverts_the_mass_matrix_with_gravity():
    # M(q)·q̈ + C(q,q̇)q̇ + g(q) = τ; at q̇ = 0: q̈ = M⁻¹(τ − g)
    body = RigidBody(load_model("panda"))
    q, tau = np.linspace(-1, 1, 9), np.linspace(2, -2, 9)
    expected = np.linalg.solve(body.mass_matrix(q), tau - body.gravity(q))
    np.testing.assert_allclose(body.aba(q, np.zeros(9), tau), expected, rtol=1e-10, atol=1e-10)


def test_outputs_go_into_the_callers_array():
    body, out = RigidBody(load_model("omni")), np.zeros(3)
    result = body.aba(np.zeros(3), np.zeros(3), np.ones(3), out=out)
    assert result is out and np.any(out != 0)


def test_a_free_flyer_is_refused_naming_the_joint():
    model = pin.buildModelFromUrdf(str(urdf_path("omni")), pin.JointModelFreeFlyer())
    with pytest.raises(ValueError, match=r"joint 'root_joint' is a JointModelFreeFlyer"):
        arrays_of(model)


def test_a_spherical_joint_is_refused_naming_the_joint():
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "shoulder")
    model.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(ValueError, match=r"joint 'shoulder' is a JointModelSpherical"):
        RigidBody(model)
