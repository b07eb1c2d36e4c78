"""Propagators, length laws and invariants."""

import numpy as np
import pytest
from scipy.integrate import simpson

from tether_gym.physics import eom, halo, integrate, invariants, laws, units

# Southern Genesis halo (Sec. IV.A), corrected from the printed digits.
_GENESIS = halo.paper_orbit("genesis_south")
GENESIS_SOUTH = (_GENESIS.x0, _GENESIS.z0, _GENESIS.vy0)
GENESIS_PERIOD_TAU = _GENESIS.period


def formation_state(l_unused=None, spin=10.0, phi_deg=(85.0, 95.0), orbit=GENESIS_SOUTH):
    x0, z0, vy0 = orbit
    q = np.array([x0, 0.0, z0, 0.0, np.pi, np.radians(phi_deg[0]), np.radians(phi_deg[1])])
    qd = np.array([0.0, vy0, 0.0, spin, spin, 0.0, 0.0])
    return eom.pack_state(q, qd)


MU = np.array([1 / 3, 1 / 3])


def test_laws_closed_forms_and_switch_times():
    l0 = np.array([units.km_to_nd(10.0)] * 2)
    lf = np.array([units.km_to_nd(50.0)] * 2)
    lin = laws.LinearLaw(l0, 3e-5, lf)
    # physics notes: 10 -> 50 km at lambda_C = 3e-5 takes tau = 0.8909 (51.8 days)
    assert lin.switch_times()[-1] == pytest.approx(0.8909, abs=1e-4)
    assert units.tau_to_days(lin.switch_times()[-1]) == pytest.approx(51.8, abs=0.05)
    l, ld, ldd = lin.evaluate(0.5)
    np.testing.assert_allclose(l, l0 + 3e-5 * 0.5)
    np.testing.assert_allclose(ld, 3e-5)
    np.testing.assert_allclose(ldd, 0.0)
    l, ld, ldd = lin.evaluate(2.0)
    np.testing.assert_allclose(l, lf)
    np.testing.assert_allclose(ld, 0.0)
    ex = laws.ExponentialLaw(units.m_to_nd(50.0), 0.3, units.m_to_nd(500.0))
    # ln(10)/0.3 = 7.6753 tau = 446 days (paper Sec. IV.C)
    assert ex.switch_times()[-1] == pytest.approx(np.log(10) / 0.3, rel=1e-14)
    assert units.tau_to_days(ex.switch_times()[-1]) == pytest.approx(446.2, abs=0.1)
    l, ld, ldd = ex.evaluate(1.0)
    np.testing.assert_allclose(l, units.m_to_nd(50.0) * np.exp(0.3))
    np.testing.assert_allclose(ld, 0.3 * l)
    np.testing.assert_allclose(ldd, 0.09 * l)
    with pytest.raises(ValueError, match="rate"):
        laws.ExponentialLaw(1e-6, 0.3, 1e-7)
    with pytest.raises(ValueError, match="l0"):
        laws.LinearLaw([-1e-6], 1e-6, [1e-5])


def test_units_table():
    assert units.ELL_M / 1e3 == pytest.approx(2_158_406.33, abs=0.01)
    assert units.LENGTH_UNIT_M / 1e3 == pytest.approx(1_496_555.36, abs=0.01)
    assert units.TAU_PER_DAY == pytest.approx(0.0172021536, rel=1e-9)
    assert units.VELOCITY_UNIT_M_S == pytest.approx(297.96, abs=0.01)
    assert units.ACCELERATION_UNIT_M_S2 == pytest.approx(5.93e-5, rel=1e-3)
    assert units.m_to_nd(200.0) == pytest.approx(1.3364e-7, rel=1e-4)


def test_jacobi_integral_conserved_over_two_halo_periods():
    """Constant 1000 km tethers (their share of h is ~1e-5, visible at 1e-12)."""
    l = np.full(2, units.km_to_nd(1000.0))
    y0 = formation_state(spin=10.0)
    law = laws.ConstantLength(l)
    t_end = 2 * GENESIS_PERIOD_TAU
    tr = integrate.propagate_reference(y0, (0, t_end), law, MU, t_eval=np.linspace(0, t_end, 200),
                                       detect_slack=False)
    h = invariants.jacobi_energy(tr.y, l, np.zeros(2), MU)
    assert np.max(np.abs(h - h[0])) / abs(h[0]) <= 1e-12
    # the tethers' share is far above that level, so the test sees it
    parent_only = invariants.jacobi_energy(tr.y[:1], np.full(2, 1e-30), np.zeros(2), MU)
    assert abs(h[0] - parent_only[0]) / abs(h[0]) > 1e-7


@pytest.mark.parametrize("thrust", [None, np.array([2e-3, -1e-3, 5e-4])])
def test_energy_balance_with_exponential_law_and_thrust(thrust):
    l0 = np.full(2, units.km_to_nd(1000.0))
    law = laws.ExponentialLaw(l0, 0.3, 2 * l0)
    t_end = law.switch_times()[-1]
    y0 = formation_state(spin=10.0)
    t = np.linspace(0, t_end, 4001)
    tr = integrate.propagate_reference(y0, (0, t_end), law, MU, parent_force=thrust, t_eval=t,
                                       detect_slack=False)
    # the law's closed form on the open ramp (at the switch itself l' jumps to 0)
    l = l0 * np.exp(0.3 * t)[:, None]
    ld = 0.3 * l
    h = invariants.jacobi_energy(tr.y, l, ld, MU)
    fp = None if thrust is None else np.broadcast_to(thrust, (t.size, 3))
    p = invariants.power(tr.y, l, ld, tr.tension, MU, fp)
    work = simpson(p, x=t)
    assert abs(work) > 1e-6  # the balance is not trivially zero
    assert abs((h[-1] - h[0]) - work) <= 1e-9 * np.trapezoid(np.abs(p), t) + 1e-13


def test_fast_matches_reference_and_stops_at_switch():
    l0 = np.full(2, units.m_to_nd(200.0))
    law = laws.LinearLaw(l0, units.m_to_nd(100.0) * 2, 2 * l0)  # reaches 400 m at tau 1
    y0 = formation_state(spin=100.0)
    t = np.array([0.0, 0.5, 1.0, 1.5])
    fast = integrate.propagate_fast(y0, (0, 1.5), law, MU, t_eval=t)
    ref = integrate.propagate_reference(y0, (0, 1.5), law, MU, t_eval=t)
    qf, qdf = fast.angles()
    qr, qdr = ref.angles()
    np.testing.assert_allclose(fast.y[:, :6], ref.y[:, :6], rtol=0, atol=1e-10)
    np.testing.assert_allclose(qdf[:, 3:], qdr[:, 3:], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(np.cos(qf[:, 3:] - qr[:, 3:]), 1.0, atol=1e-14)
    np.testing.assert_allclose(fast.tension, ref.tension, rtol=1e-7)
    # angular momentum about the parent: the inertial spin (theta' + 1) goes as
    # 1/l^2, so doubling l divides it by ~4 (to the few per cent that the tidal
    # torque, ~12 n^2 against a spin of 100 n, and phi = 85/95 deg allow)
    ratio = (qdf[-1, 3] + 1) / (qdf[0, 3] + 1)
    assert ratio == pytest.approx(0.25, rel=0.02)


def test_exponential_retrieval_spin_up_fast_propagator():
    """Sec. IV.C, Fig. 12: 500 m -> 50 m, lambda_e = -0.3 on the southern Genesis halo.

    Angular momentum about the parent (inertial spin (theta' + 1) l^2 sin^2 phi
    constant for a light rotor) gives theta'_end + 1 = 31 * (500/50)^2 = 3100.
    The paper reports 'about 3000 n' and phi within about +-6 deg of 90 deg.
    """
    l0 = np.full(2, units.m_to_nd(500.0))
    law = laws.ExponentialLaw(l0, -0.3, l0 / 10)
    t_end = law.switch_times()[-1] + 0.1
    y0 = formation_state(spin=30.0)
    tr = integrate.propagate_fast(y0, (0, t_end), law, MU, t_eval=np.linspace(0, t_end, 400))
    q, qd = tr.angles()
    spin_end = qd[-1, 3:5]
    np.testing.assert_allclose(spin_end + 1, 3100, rtol=0.05)
    assert np.all(np.abs(np.degrees(q[:, 5:7]) - 90) < 6.5)
    assert np.all(tr.tension > 0)


def test_propagator_bad_input():
    y0 = formation_state()
    law = laws.ConstantLength(np.full(2, 1e-7))
    with pytest.raises(ValueError, match="y0"):
        integrate.propagate_fast(y0[:-1], (0, 1), law, MU)
    bad = y0.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="y0 must be finite"):
        integrate.propagate_reference(bad, (0, 1), law, MU)
    with pytest.raises(ValueError, match="law has 2 tethers"):
        integrate.propagate_fast(y0, (0, 1), law, [0.3])
    with pytest.raises(ValueError, match="t_span"):
        integrate.propagate_fast(y0, (0, np.inf), law, MU)
    cl = laws.CallableLaw(lambda t: (np.full(2, 1e-7), np.zeros(2), np.zeros(2)), 2)
    with pytest.raises(ValueError, match="compiled"):
        integrate.propagate_fast(y0, (0, 1), cl, MU)


def test_callable_law_reference_equals_builtin():
    l0 = units.m_to_nd(200.0)
    ex = laws.ExponentialLaw(np.full(2, l0), 0.2, np.full(2, 3 * l0))
    cl = laws.CallableLaw(ex.evaluate, 2, switch_times=ex.switch_times())
    y0 = formation_state()
    a = integrate.propagate_reference(y0, (0, 0.3), ex, MU)
    b = integrate.propagate_reference(y0, (0, 0.3), cl, MU)
    np.testing.assert_allclose(a.y, b.y, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_exponential_retrieval_fast_vs_reference():
    """The benchmark's accuracy claim, as a test (slow: ~10 s of reference run)."""
    l0 = np.full(2, units.m_to_nd(500.0))
    law = laws.ExponentialLaw(l0, -0.3, l0 / 10)
    t_end = law.switch_times()[-1]
    y0 = formation_state(spin=30.0)
    fast = integrate.propagate_fast(y0, (0, t_end), law, MU)
    ref = integrate.propagate_reference(y0, (0, t_end), law, MU, rtol=1e-10, atol=1e-12)
    qf, qdf = fast.angles()
    qr, qdr = ref.angles()
    assert np.max(np.abs(qdf[-1, 3:5] / qdr[-1, 3:5] - 1)) < 1e-6
    assert np.max(np.abs(np.degrees(qf[-1, 5:7] - qr[-1, 5:7]))) < 1e-4
