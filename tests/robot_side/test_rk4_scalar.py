"""RK4 in Python floats for the 3-joint Omni gives the numpy stages' bits
(docs/decisions/0002-compiled-tick.md)."""

from __future__ import annotations

import numpy as np
import pytest

from robot_side.plant import Plant
from robot_side.rk4_scalar import fits
from robot_side.robots import load_model


@pytest.mark.parametrize("damping", [0.0, 0.12])
@pytest.mark.parametrize("substeps", [1, 3])
def test_scalar_rk4_equals_the_numpy_stages_bit_for_bit(damping, substeps):
    model = load_model("omni")
    assert fits(model)
    rng = np.random.default_rng(11)
    q0, v0 = rng.normal(size=3), rng.normal(size=3)
    scalar = Plant(model, 0.001, substeps, damping, q0, v0)
    numpy_stages = Plant(model, 0.001, substeps, damping, q0, v0)
    numpy_stages._scalar = None  # force the general path
    for _ in range(300):  # a swinging, torqued arm: every stage matters
        tau = rng.normal(scale=0.3, size=3)
        scalar.step(tau)
        numpy_stages.step(tau)
        assert scalar.q.tobytes() == numpy_stages.q.tobytes()
        assert scalar.v.tobytes() == numpy_stages.v.tobytes()


def test_only_three_joint_vector_space_models_take_the_scalar_path():
    assert fits(load_model("omni"))
    assert not fits(load_model("ur5"))  # 6 joints: the numpy stages
