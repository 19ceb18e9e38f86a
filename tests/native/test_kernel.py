"""The kernel library is used only where it reproduces Pinocchio (wavebed/native/kernel.py)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robot_side.robots import load_model
from wavebed.native import kernel
from wavebed.native.kernel import Unavailable, first_mismatch, load


def test_the_library_is_built_by_the_install_and_matches_the_imported_pinocchio():
    library = load()  # pip install -e . builds it (setup.py); CI installs so
    assert library.pinocchio_version == pin.__version__


@pytest.mark.parametrize("robot", ["omni", "panda", "ur5"])
def test_the_kernels_dynamics_are_pinocchios_bit_for_bit(robot):
    model = load_model(robot)
    dynamics = load().dynamics(model)  # raises Unavailable on any mismatch
    data, rng = model.createData(), np.random.default_rng(5)
    q, v, tau = (rng.normal(size=model.nv) for _ in range(3))
    assert dynamics.aba(q, v, tau).tobytes() == pin.aba(model, data, q, v, tau).tobytes()
    assert dynamics.gravity(q).tobytes() == pin.computeGeneralizedGravity(model, data, q).tobytes()


def test_a_model_other_than_the_kernels_is_caught_by_the_check():
    model = load_model("omni")
    dynamics = load().dynamics(model)
    assert load().dynamics(model) is dynamics  # checked once per model
    heavier = model.copy()
    heavier.inertias[2].mass = heavier.inertias[2].mass * 1.001
    assert first_mismatch(dynamics, model) == ""
    assert first_mismatch(dynamics, heavier) == "ABA"


def test_a_library_built_against_another_pinocchio_is_refused(monkeypatch):
    monkeypatch.setattr(kernel, "_LIBRARY", None)
    monkeypatch.setattr(pin, "__version__", "0.0.1")
    with pytest.raises(Unavailable, match=r"built against Pinocchio .* this process has 0.0.1"):
        load()


def test_a_missing_library_says_how_to_build_it(monkeypatch):
    monkeypatch.setattr(kernel, "_LIBRARY", None)
    monkeypatch.setattr(kernel, "library_path", lambda: None)
    with pytest.raises(Unavailable, match="not built"):
        load()
