"""physics/laws.py: the one implementation of Eqs. 26 and 27 (``ramp``), in its Python and
compiled forms, against the closed forms of the paper's laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tether_gym.physics import laws, units
from tether_gym.physics.laws import SEG_EXP, SEG_POLY, ramp, ramp_nb


def test_exponential_ramp_doubles_in_ln2_over_lambda():
    lam = 0.3  # the paper's deployment exponent [1/tau]
    l, ld, ldd = ramp(SEG_EXP, 2.0, lam, 0.0, math.log(2.0) / lam)
    assert l == pytest.approx(4.0, rel=1e-15)
    assert ld == pytest.approx(lam * 4.0, rel=1e-15)
    assert ldd == pytest.approx(lam * lam * 4.0, rel=1e-15)


def test_linear_ramp_is_eq26_and_the_poly_piece_has_constant_acceleration():
    # the static law: 10 -> 50 km at lambda_C = 3e-5 eps*ell*n reaches 50 km at 51.79 days
    lam_c = units.m_s_to_nd(8.94e-3)
    t_end = units.days_to_tau(51.79)
    l, ld, ldd = ramp(SEG_POLY, units.m_to_nd(10e3), lam_c, 0.0, t_end)
    assert units.nd_to_m(l) == pytest.approx(50e3, rel=2e-3)
    assert ld == lam_c and ldd == 0.0
    l, ld, ldd = ramp(SEG_POLY, 1.0, 0.5, -0.2, 3.0)
    assert (l, ld, ldd) == pytest.approx((1.0 + 1.5 - 0.9, 0.5 - 0.6, -0.2), rel=1e-15)


@pytest.mark.parametrize("kind", [SEG_EXP, SEG_POLY])
def test_python_and_compiled_forms_agree_and_derivatives_are_consistent(kind):
    rng = np.random.default_rng(0)
    l0, p1, p2 = 1.7, -0.4, 0.05
    s = rng.uniform(0.0, 3.0, 50)
    l, ld, ldd = ramp(kind, l0, p1, p2, s)  # vectorised (numpy)
    compiled = np.array([ramp_nb(kind, l0, p1, p2, s[k]) for k in range(s.size)]).T
    # the same arithmetic; numpy's vectorised exp and libm's may differ in the last bit
    np.testing.assert_allclose(compiled, np.array([l, ld, ldd]), rtol=1e-15, atol=0.0)
    h = 1e-6
    lp, ldp, _ = ramp(kind, l0, p1, p2, s + h)
    lm, ldm, _ = ramp(kind, l0, p1, p2, s - h)
    np.testing.assert_allclose((lp - lm) / (2 * h), ld, rtol=1e-8)
    np.testing.assert_allclose((ldp - ldm) / (2 * h), ldd, rtol=1e-7, atol=1e-12)


def test_waypoint_lengths_hit_every_waypoint_and_hold_after_the_last():
    wt = np.array([0.0, 1.0, 3.0])
    wl = np.array([[1.0, 2.0], [10.0, 4.0], [5.0, 5.0]])
    sched, target = np.empty(2), np.empty(2)
    for interp in (0, 1):
        for k in range(3):
            laws.waypoint_lengths(wt, wl, interp, wt[k], sched, target)
            np.testing.assert_allclose(sched, wl[k], rtol=1e-15)
        laws.waypoint_lengths(wt, wl, interp, 9.0, sched, target)
        np.testing.assert_array_equal(sched, wl[-1])
    # half-way through the first leg: arithmetic (Eq. 26) and geometric (Eq. 27) means
    laws.waypoint_lengths(wt, wl, 0, 0.5, sched, target)
    np.testing.assert_allclose(sched, [5.5, 3.0], rtol=1e-15)
    np.testing.assert_array_equal(target, wl[1])
    laws.waypoint_lengths(wt, wl, 1, 0.5, sched, target)
    np.testing.assert_allclose(sched, [math.sqrt(10.0), math.sqrt(8.0)], rtol=1e-14)
