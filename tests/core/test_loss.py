"""The receivers' loss policies (wavebed/core/loss.py) on one port."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wavebed.core.loss import LossPolicy
from wavebed.core.scattering import WaveImpedance

END = WaveImpedance(0.04)  # the robot end of paper_fig6 (b = 0.04, Sec. V)
QDOT = np.array([0.3, -0.2, 0.1])


def _out_of(z: np.ndarray) -> np.ndarray:
    return END.velocity_end(z, QDOT)[1]  # v1 sent back for an incoming z


def test_passive_hold_spends_no_more_than_the_delivered_unused_energy():
    held = np.array([0.2, -0.1, 0.05])
    energy = 0.5 * float(held @ held)
    loss = LossPolicy("passive_hold")
    loss.feed(0.25 * energy)  # a quarter of the held sample's energy was delivered unused
    used = loss.wave(held, _out_of)
    assert 0.5 * float(used @ used) == pytest.approx(0.25 * energy, rel=1e-12)
    assert loss.budget == pytest.approx(0.0, abs=1e-18)
    np.testing.assert_array_equal(loss.wave(held, _out_of), 0.0)  # nothing left: zero


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_unused_energy_is_no_budget(bad):
    # a superseded NaN/inf sample has no energy to give: the NaN budget made
    # min(α, √(budget/E)) return α, a full (port-bounded) hold with no budget
    loss = LossPolicy("passive_hold")
    loss.feed(bad)
    assert loss.budget == 0.0
    np.testing.assert_array_equal(loss.wave(np.array([0.2, -0.1, 0.05]), _out_of), 0.0)
