"""The Hill-type muscle model at known points of its curves, and its dynamics against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dogbo_sim import muscles as m
from dogbo_sim.vnmc_parameters import MUSCLES, NAMES, VAS, MuscleConstants


def test_force_length_is_one_at_the_optimum_and_five_percent_at_the_width():
    assert m.force_length(0.11, 0.11) == 1.0
    assert m.force_length(0.11 * (1 + m.WIDTH), 0.11) == pytest.approx(0.05)
    assert m.force_length(0.11 * (1 - m.WIDTH), 0.11) == pytest.approx(0.05)
    # half the width: exp(ln 0.05 / 8)
    assert m.force_length(0.11 * (1 + m.WIDTH / 2), 0.11) == pytest.approx(0.05 ** (1 / 8))


def test_force_velocity_at_known_points():
    assert m.force_velocity(0.0) == 1.0
    assert m.force_velocity(m.VMAX) == 0.0
    assert m.force_velocity(2 * m.VMAX) == 0.0
    # half the fastest shortening: (vmax/2) / (vmax (1 + K/2)) = 1 / 7 with K = 5
    assert m.force_velocity(m.VMAX / 2) == pytest.approx(1 / 7)
    # lengthening: N + (N - 1) (vmax + v) / (7.56 K v - vmax); at v = -vmax (12 lopt/s) it is N
    assert m.force_velocity(-m.VMAX) == pytest.approx(m.N_ECC)
    assert m.force_velocity(1e6) == pytest.approx(m.N_ECC + (m.N_ECC - 1) / (7.56 * m.K_CURV), rel=1e-4)
    # continuous at 0 from both sides
    assert m.force_velocity(-1e-9) == pytest.approx(1.0) and m.force_velocity(1e-9) == pytest.approx(1.0)


def test_force_velocity_slope_matches_a_finite_difference():
    for v in (-8.0, -2.0, -0.1, 0.1, 2.0, 10.0):
        h = 1e-6
        numeric = (m.force_velocity(v + h) - m.force_velocity(v - h)) / (2 * h)
        assert m.force_velocity_slope(v) == pytest.approx(numeric, rel=1e-5)


def _bank(c: MuscleConstants, dt: float = 0.001) -> m.MuscleBank:
    return m.MuscleBank([c], [c.l_opt + c.l_slack], dt)


def test_activation_follows_its_closed_form():
    vas = MUSCLES[VAS]
    bank = _bank(vas)
    rest = np.array([vas.l_opt + vas.l_slack])
    a0 = float(bank.activation[0])
    for n in range(1, 60):
        bank.step(np.array([0.7]), rest)
        assert bank.activation[0] == pytest.approx(m.activation_closed_form(a0, 0.7, n * 0.001), rel=1e-12)
    # and falls back the same way, a stimulation of 0 clipped to the pre-activation
    a1 = float(bank.activation[0])
    for n in range(1, 30):
        bank.step(np.array([0.0]), rest)
        assert bank.activation[0] == pytest.approx(m.activation_closed_form(a1, m.PRE_ACTIVATION, n * 0.001),
                                                   rel=1e-12)


def test_full_activation_at_the_reference_length_settles_at_fmax():
    """Isometric at lopt + l_slack (1 + eps_ref): the steady state has the fibre at lopt (f_l = 1, v = 0)
    and the tendon at its reference strain, so the force is Fmax."""
    bank = m.MuscleBank(MUSCLES, [c.l_opt + c.l_slack for c in MUSCLES], 0.001)
    lengths = np.array([c.l_opt + c.l_slack * (1 + m.EPS_REF) for c in MUSCLES])
    for _ in range(600):
        forces = bank.step(np.ones(6), lengths)
    for k, c in enumerate(MUSCLES):
        assert forces[k] == pytest.approx(c.f_max, rel=0.01), c.name
        assert bank.fibre_length[k] == pytest.approx(c.l_opt, rel=0.01), c.name


def _stretch_run(c: MuscleConstants, substeps: int) -> np.ndarray:
    """Force over 1 s: the unit stretched +-3 cm at 2 Hz, stimulated 0.8 from 0.2 to 0.5 s."""
    dt = 0.001 / substeps
    l0 = c.l_opt + c.l_slack
    bank = _bank(c, dt)
    out = []
    for i in range(1000):
        stim = np.array([0.8 if 0.2 < i * 0.001 < 0.5 else 0.01])
        for k in range(substeps):
            bank.step(stim, np.array([l0 + 0.03 * math.sin(4 * math.pi * (i * 0.001 + k * dt))]))
        out.append(float(bank.force[0]))
    return np.array(out)


@pytest.mark.parametrize("c", MUSCLES, ids=NAMES)
def test_one_millisecond_steps_match_a_fine_reference(c):
    """Explicit steps of 1 ms were off by several Fmax here; the implicit step stays within 3% of Fmax of
    32 times finer steps."""
    coarse, fine = _stretch_run(c, 1), _stretch_run(c, 32)
    assert np.abs(coarse - fine).max() < 0.03 * c.f_max
    assert fine.max() > 0.9 * c.f_max  # the test did load the muscle
