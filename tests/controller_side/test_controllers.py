"""The set-point controllers (3) and (24)."""

from __future__ import annotations

import numpy as np

from controller_side.controllers import PositionFeedbackController, StateController


def test_state_controller_stiffness_is_K2_times_xc_minus_qd():
    K2, qd = np.array([0.4, 0.6, 0.6]), np.array([0.4, 0.5, 0.3])  # Fig. 6 gains (Sec. V)
    c = StateController(np.full(3, 0.04), K2, qd, xc0=np.array([0.1, -0.1, 0.2]))
    np.testing.assert_allclose(c.stiffness(), K2 * (np.array([0.1, -0.1, 0.2]) - qd), rtol=1e-15)


def test_state_controller_integrates_uc_forward_euler():
    # (3): ẋc = uc; one period dt at constant uc moves xc by uc·dt exactly.
    c = StateController(np.ones(2), np.ones(2), np.zeros(2), xc0=np.array([1.0, -1.0]))
    for _ in range(1000):
        c.advance(np.array([0.5, -2.0]), 0.001)
    np.testing.assert_allclose(c.xc, [1.5, -3.0], rtol=1e-12)  # 1000 rounded additions


def test_state_controller_does_not_alias_its_initial_state():
    xc0 = np.zeros(3)
    c = StateController(np.ones(3), np.ones(3), np.zeros(3), xc0)
    c.advance(np.ones(3), 0.1)
    np.testing.assert_array_equal(xc0, 0.0)


def test_position_feedback_stiffness_uses_the_received_position():
    # (24): yc = K1 uc + K2 (q(t − T1) − qd); the stiffness part has no state.
    K2, qd = np.array([0.25, 0.33, 0.37]), np.array([0.4, 0.5, 0.3])  # Fig. 8 gains (Sec. V)
    c = PositionFeedbackController(np.full(3, 0.05), K2, qd)
    q_delayed = np.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(c.stiffness(q_delayed), K2 * (q_delayed - qd), rtol=1e-15)
    np.testing.assert_allclose(c.stiffness(qd), 0.0, atol=0.0)
