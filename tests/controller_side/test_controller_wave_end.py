"""The controller's end of the scattering transformation (4), solved with y_c = K1·u_c + w."""

from __future__ import annotations

import numpy as np
import pytest

from controller_side.wave_end import ControllerWaveEnd
from wavebed.core.scattering import waves

# A few flops per output: errors are a few ulps of |yc| + b|uc| (measured
# ≤ 5e-16 relative); 1e-13 leaves ample headroom.
REL = 1e-13


@pytest.mark.parametrize(
    ("b", "K1"),
    [
        (0.04, [0.04, 0.04, 0.04]),  # K1 = b, Fig. 6 (Sec. V)
        (0.05, [0.05, 0.05, 0.05]),  # K1 = b, Figs. 7-9 (Sec. V)
        (0.04, [0.01, 0.2, 1.0]),  # K1 ≠ b (reflecting), per joint
    ],
)
def test_controller_wave_end_outputs_satisfy_equation_4_and_controller_form(b, K1):
    K1 = np.array(K1)
    rng = np.random.default_rng(11)
    end = ControllerWaveEnd(b, K1)
    for _ in range(200):
        v2, w = rng.normal(size=3), rng.normal(size=3) * 10.0 ** rng.uniform(-2, 1)
        uc, yc, z2 = end.step(v2, w)
        scale = np.max(np.abs(yc) + b * np.abs(uc) + np.abs(w))
        # (4): v2 = (yc + b uc)/√(2b), z2 = (yc − b uc)/√(2b)
        v_ref, z_ref = waves(yc, uc, b)
        assert np.max(np.abs(v2 - v_ref)) <= REL * scale
        assert np.max(np.abs(z2 - z_ref)) <= REL * scale
        # (3)/(24): yc = K1 uc + w
        assert np.max(np.abs(yc - (K1 * uc + w))) <= REL * scale


def test_controller_wave_end_is_lossless_port_between_waves_and_power_pair():
    # ½(|v2|² − |z2|²) = ycᵀuc: what the waves deliver is what the controller receives.
    b, K1 = 0.05, np.full(3, 0.05)
    uc, yc, z2 = ControllerWaveEnd(b, K1).step(
        np.array([0.3, -0.2, 0.1]), np.array([0.02, 0, -0.1])
    )
    v2 = np.array([0.3, -0.2, 0.1])
    assert 0.5 * (v2 @ v2 - z2 @ z2) == pytest.approx(yc @ uc, rel=1e-13)


def test_matched_controller_reflects_only_the_spring_term():
    # With K1 = b: uc = (√(2b) v2 − w)/(2b) and yc = b uc + w, so
    # z2 = (yc − b uc)/√(2b) = w/√(2b) whatever v2 is: the incoming wave is
    # absorbed, not reflected [20]; only the stiffness term goes back.
    b = 0.04
    end = ControllerWaveEnd(b, np.full(3, b))
    w = np.array([0.1, -0.05, 0.2])
    for v2 in (np.zeros(3), np.array([1.0, 2.0, -3.0])):
        _, _, z2 = end.step(v2, w)
        np.testing.assert_allclose(z2, w / np.sqrt(2 * b), rtol=1e-13, atol=1e-16)
