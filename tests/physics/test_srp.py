"""Solar radiation pressure (issue 14, part 3): closed forms and invariants.

The closed forms are derived in tether_gym/physics/srp.py's docstring from the static balance
of a collinear formation along x at L2 (each body: m (U r + a) +- T u = 0), independently of
the equations of motion that are checked here."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from tether_gym.physics import eom, halo, integrate, invariants, laws, srp, units

MU = np.array([1 / 3, 1 / 3])


def pair_at_rest(x_parent, length_nd):
    """Two tethers along +x and -x, at rest in the rotating frame."""
    q = np.array([x_parent, 0.0, 0.0, 0.0, math.pi, math.pi / 2, math.pi / 2])
    return eom.pack_state(q, np.zeros(7)), np.full(2, length_nd)


def test_pressure_and_a_realistic_acceleration():
    # 1361 W/m^2 / c at 1 AU = 4.54e-6 N/m^2; issue 14 quotes 4.6-9 uN on 1 m^2 (C_r 1-2)
    assert srp.PRESSURE_1AU_N_M2 == pytest.approx(4.54e-6, rel=1e-3)
    force = srp.accelerations_m_s2(1.0, 1.0, [1.0, 2.0], srp.PRESSURE_1AU_N_M2)
    assert force[0] == pytest.approx(4.54e-6, rel=1e-3) and force[1] == pytest.approx(9.08e-6,
                                                                                      rel=1e-3)
    with pytest.raises(ValueError, match="masses > 0"):
        srp.accelerations_m_s2(1.0, 0.0, 1.3)


def test_uniform_srp_moves_the_parent_and_leaves_the_tethers_alone():
    """Equal accelerations: the relative dynamics and the tensions are exactly unchanged and
    the parent's acceleration gains a (a uniform field is a frame acceleration)."""
    orbit = halo.paper_orbit("genesis_south")
    q = np.array([orbit.x0, 0.0, orbit.z0, 0.3, 2.9, 1.4, 1.7])
    qd = np.array([0.0, orbit.vy0, 0.0, 10.0, 10.5, 0.2, -0.1])
    y = eom.pack_state(q, qd)
    l, ld, ldd = np.full(2, 1e-6), np.array([1e-8, -2e-8]), np.array([1e-9, 0.0])
    a = 1.5e-3
    fp, fsub = srp.rhs_forces(a, [a, a], MU)
    dy0, t0 = eom.internal_rhs(y, l, ld, ldd, MU)
    dy1, t1 = eom.internal_rhs(y, l, ld, ldd, MU, fp, fsub)
    np.testing.assert_allclose(dy1[6:], dy0[6:], rtol=0, atol=1e-12 * np.abs(dy0[6:]).max())
    np.testing.assert_allclose(t1, t0, rtol=1e-10)
    np.testing.assert_allclose(dy1[3:6] - dy0[3:6], [a, 0.0, 0.0], rtol=1e-12, atol=1e-16)


def test_equilibrium_shift_under_uniform_srp():
    """The closed form dx = -a/U_xx against the root of the full Hill field, and the formation
    placed there is at rest."""
    a = srp.to_nd(srp.accelerations_m_s2(1.0, 100.0, 1.3))  # 1 m^2 per 100 kg, C_r 1.3
    assert 5e-4 < a < 2e-3  # 5.8e-8 m/s^2
    root = brentq(lambda x: eom._hill_x(x, 0.0, 0.0) + a, -0.01, 0.0, xtol=1e-16)
    assert root == pytest.approx(srp.equilibrium_shift(a), rel=2e-3)  # second order: ~ a/U_xx
    assert units.nd_to_m(abs(root)) / 1e3 > 100.0  # the equilibrium moves by ~200 km
    # a 10 m formation (its own static offset, x_e ~ l^2, is ~1e-17 here)
    y, l = pair_at_rest(root, units.m_to_nd(10.0))
    fp, fsub = srp.rhs_forces(a, [a, a], MU)
    dy, _ = eom.internal_rhs(y, l, np.zeros(2), np.zeros(2), MU, fp, fsub)
    assert abs(dy[3]) < 1e-12 * a


@pytest.mark.parametrize("a_sub", [[2.0, 0.5], [0.2, 0.2], [3.0, 1.0]])
def test_differential_srp_changes_each_tension_by_the_closed_form(a_sub):
    """Static pair along +-x: T_i changes by (a_i - a_bar) u_i.x, a_bar the mass-weighted
    mean (in units of a parent acceleration of 1e-3)."""
    scale = 1e-3
    a_p, a_s = 1.0 * scale, np.array(a_sub) * scale
    y, l = pair_at_rest(0.0, units.m_to_nd(10e3))
    _, t0 = eom.internal_rhs(y, l, np.zeros(2), np.zeros(2), MU)
    fp, fsub = srp.rhs_forces(a_p, a_s, MU)
    _, t1 = eom.internal_rhs(y, l, np.zeros(2), np.zeros(2), MU, fp, fsub)
    u = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    np.testing.assert_allclose(t1 - t0, srp.tension_change(a_p, a_s, MU, u), rtol=1e-9,
                               atol=1e-15)
    # the tether of the sunward subsatellite (u = -x) loses tension when it is pushed harder
    if a_s[1] > srp.mean_acceleration(a_p, a_s, MU):
        assert t1[1] < t0[1]


def test_jacobi_energy_with_the_srp_potential_is_conserved():
    """Constant lengths on the halo with a differential SRP: the Jacobi energy changes by the
    SRP's work, and the Jacobi energy plus the uniform field's potential stays constant."""
    orbit = halo.paper_orbit("genesis_south")
    q = np.array([orbit.x0, 0.0, orbit.z0, 0.0, math.pi, math.radians(85.0), math.radians(95.0)])
    qd = np.array([0.0, orbit.vy0, 0.0, 10.0, 10.0, 0.0, 0.0])
    y0 = eom.pack_state(q, qd)
    l = np.full(2, units.km_to_nd(1000.0))
    a_p, a_s = 2e-3, np.array([1e-3, 3e-3])
    fp, fsub = srp.rhs_forces(a_p, a_s, MU)
    t_end = orbit.period
    t = np.linspace(0.0, t_end, 200)
    tr = integrate.propagate_reference(y0, (0.0, t_end), laws.ConstantLength(l), MU,
                                       parent_force=fp, sub_force=fsub, t_eval=t,
                                       detect_slack=False)
    h = invariants.jacobi_energy(tr.y, l, np.zeros(2), MU)
    c = h + srp.potential(tr.y, l, a_p, a_s, MU)
    assert np.max(np.abs(c - c[0])) <= 1e-12 * abs(c[0])
    assert np.max(np.abs(h - h[0])) > 1e3 * np.max(np.abs(c - c[0]))  # the work is visible
    fast = integrate.propagate_fast(y0, (0.0, t_end), laws.ConstantLength(l), MU,
                                    parent_force=fp, sub_force=fsub, t_eval=t)
    np.testing.assert_allclose(fast.y[:, :6], tr.y[:, :6], rtol=0, atol=1e-9)


def test_spin_needed_to_carry_a_differential_acceleration():
    # l (theta' + 1)^2 n^2 = delta a, both ways
    da = srp.tension_to_carry_m_s2(10.0, 200.0)
    assert da == pytest.approx(200.0 * 121.0 * units.N_RAD_S**2)
    assert srp.spin_to_carry(da, 200.0) == pytest.approx(10.0)
