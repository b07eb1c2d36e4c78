"""Equations of motion against independent code paths.

* Euler–Lagrange residuals of the Lagrangian of Eqs. (4)–(8), (10)–(11),
  differentiated by torch autograd (no equation of motion is written there).
* The paper's printed angle form, Eqs. (12)–(13) with Appendix A corrected
  (physics notes, errata 1–3), solved as a linear system: a second derivation.
* The printed equations agree with the corrected ones exactly where the notes
  say the misprints cancel (symmetric collinear formation).
* Accuracy as l -> 0 (the O(l) cancellation is analytic).
"""

import numpy as np
import pytest
import torch

from tether_gym.physics import eom
from tether_gym.physics.units import EPS

K = 1.0 / EPS**3


def random_case(rng, n_sub, l_range=(0.01, 0.1)):
    mu = rng.uniform(0.05, 0.8 / n_sub, n_sub)
    q = np.concatenate([rng.normal(0, 0.2, 3), rng.uniform(-3, 3, n_sub),
                        rng.uniform(0.3, 2.8, n_sub)])
    qd = rng.normal(0, 1.0, 3 + 2 * n_sub)
    qd[3:3 + n_sub] += rng.uniform(-30, 30, n_sub)
    l = rng.uniform(*l_range, n_sub)
    ld = rng.normal(0, 0.3, n_sub) * l
    ldd = rng.normal(0, 0.3, n_sub) * l
    fp = rng.normal(0, 0.05, 3)
    return q, qd, l, ld, ldd, mu, fp


def lagrangian(Q, Qd, mu):
    """L / (m n^2 (eps ell)^2) for Q = [x, y, z, th_1..N, ph_1..N, l_1..N] (torch)."""
    n = mu.shape[0]
    x, y, z = Q[0], Q[1], Q[2]
    th, ph, l = Q[3:3 + n], Q[3 + n:3 + 2 * n], Q[3 + 2 * n:]
    xd, yd, zd = Qd[0], Qd[1], Qd[2]
    thd, phd, ld = Qd[3:3 + n], Qd[3 + n:3 + 2 * n], Qd[3 + 2 * n:]
    X = 1.0 + x
    R = torch.stack([X, y, z])
    Rd = torch.stack([xd, yd, zd])
    Rn = torch.sqrt(R @ R)

    def body(P, V):  # rotating-frame kinetic + tidal terms per unit mass (Eqs. 4-7)
        return 0.5 * (V @ V) + (P[0] * V[1] - P[1] * V[0]) + 0.5 * (3 * P[0] ** 2 - P[2] ** 2)

    mu_p = 1.0 - mu.sum()
    L = mu_p * (body(R, Rd) + K / Rn)
    for i in range(n):
        u = torch.stack([torch.cos(th[i]) * torch.sin(ph[i]), torch.sin(th[i]) * torch.sin(ph[i]),
                         torch.cos(ph[i])])
        u_th = torch.stack([-torch.sin(th[i]) * torch.sin(ph[i]),
                            torch.cos(th[i]) * torch.sin(ph[i]), torch.zeros(())])
        u_ph = torch.stack([torch.cos(th[i]) * torch.cos(ph[i]),
                            torch.sin(th[i]) * torch.cos(ph[i]), -torch.sin(ph[i])])
        r = l[i] * u
        rd = ld[i] * u + l[i] * (thd[i] * u_th + phd[i] * u_ph)
        rho_u = (R @ u) / Rn
        # Eq. (8): 1/|R + r| expanded through l^2 / R^3
        U = (1.0 / Rn) * (1 - rho_u * l[i] / Rn + 0.5 * (3 * rho_u**2 - 1) * l[i] ** 2 / Rn**2)
        L = L + mu[i] * (body(R + r, Rd + rd) + K * U)
    return L


def euler_lagrange_residual(q, qd, qdd, l, ld, ldd, mu):
    n = mu.size
    Q = np.concatenate([q, l])
    Qd = np.concatenate([qd, ld])
    Qdd = np.concatenate([qdd, ldd])
    m = Q.size
    mu_t = torch.tensor(mu, dtype=torch.float64)

    def f(zz):
        return lagrangian(zz[:m], zz[m:], mu_t)

    zz = torch.tensor(np.concatenate([Q, Qd]), dtype=torch.float64)
    g = torch.autograd.functional.jacobian(f, zz).numpy()
    H = torch.autograd.functional.hessian(f, zz).numpy()
    res = H[m:, :m] @ Qd + H[m:, m:] @ Qdd - g[:m]
    return res[: 3 + 2 * n], res[3 + 2 * n:]


@pytest.mark.parametrize("n_sub", [1, 2, 3, 4])
def test_euler_lagrange_residuals_vanish(n_sub):
    rng = np.random.default_rng(100 + n_sub)
    for _ in range(3):
        q, qd, l, ld, ldd, mu, fp = random_case(rng, n_sub)
        qdd = eom.accelerations(q, qd, l, ld, ldd, mu, fp)
        tens = eom.tensions(q, qd, l, ld, ldd, mu, fp)
        res_q, res_l = euler_lagrange_residual(q, qd, qdd, l, ld, ldd, mu)
        # parent rows: residual = generalized force per unit total mass (Eq. 12 right side)
        np.testing.assert_allclose(res_q[:3], fp, rtol=0, atol=1e-11)
        # tether angle rows: no generalized force; the scale of each row is mu l^2 |theta''|
        scale = mu * l**2 * (1 + np.abs(qdd[3:3 + n_sub]))
        assert np.all(np.abs(res_q[3:3 + n_sub]) < 1e-11 * scale + 1e-16)
        assert np.all(np.abs(res_q[3 + n_sub:]) < 1e-11 * scale + 1e-16)
        # length rows: residual = Q_L = -mu_i T_i (Eq. 13c with T = -Q_L)
        np.testing.assert_allclose(res_l, -mu * tens, rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize("n_sub", [1, 2, 3, 4])
def test_euler_lagrange_with_generalized_forces(n_sub):
    rng = np.random.default_rng(7 + n_sub)
    q, qd, l, ld, ldd, mu, fp = random_case(rng, n_sub)
    q_th = rng.normal(0, 1e-3, n_sub)
    q_ph = rng.normal(0, 1e-3, n_sub)
    qdd = eom.accelerations(q, qd, l, ld, ldd, mu, fp, generalized_forces=(q_th, q_ph))
    res_q, _ = euler_lagrange_residual(q, qd, qdd, l, ld, ldd, mu)
    # Eqs. (13a, b) are per unit m_i; the Lagrangian is per unit total mass
    np.testing.assert_allclose(res_q[3:3 + n_sub], mu * q_th, rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(res_q[3 + n_sub:], mu * q_ph, rtol=1e-8, atol=1e-14)


@pytest.mark.parametrize("n_sub", [1, 2, 3, 4])
def test_corrected_equals_printed_form_after_errata(n_sub):
    rng = np.random.default_rng(n_sub)
    for _ in range(5):
        q, qd, l, ld, ldd, mu, fp = random_case(rng, n_sub)
        a = eom.accelerations(q, qd, l, ld, ldd, mu, fp)
        b = eom.accelerations(q, qd, l, ld, ldd, mu, fp, equations="paper-errata")
        np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-11)
        ta = eom.tensions(q, qd, l, ld, ldd, mu, fp)
        tb = eom.tensions(q, qd, l, ld, ldd, mu, fp, equations="paper-errata")
        np.testing.assert_allclose(ta, tb, rtol=1e-11)


def test_printed_equations_differ_and_coincide_when_symmetric():
    rng = np.random.default_rng(3)
    q, qd, l, ld, ldd, mu, fp = random_case(rng, 2)
    a = eom.accelerations(q, qd, l, ld, ldd, mu, fp)
    p = eom.accelerations(q, qd, l, ld, ldd, mu, fp, equations="paper")
    assert np.max(np.abs(a - p)) > 1e-3  # the misprints matter in general
    # symmetric collinear formation (u_2 = -u_1, equal masses and lengths): every
    # misprinted term of Appendix A cancels between the two tethers (physics notes)
    th1, ph1, thd, phd = 0.4, 1.2, 12.0, 0.3
    q = np.array([0.1, -0.05, 0.2, th1, th1 + np.pi, ph1, np.pi - ph1])
    qd = np.array([0.1, 0.9, -0.2, thd, thd, phd, -phd])
    mu = np.array([0.25, 0.25])
    l = np.array([0.02, 0.02])
    ld = np.array([-0.006, -0.006])
    ldd = np.array([0.0018, 0.0018])
    a = eom.accelerations(q, qd, l, ld, ldd, mu)
    p = eom.accelerations(q, qd, l, ld, ldd, mu, equations="paper")
    np.testing.assert_allclose(a, p, rtol=1e-11, atol=1e-11)


def test_accuracy_as_length_goes_to_zero():
    """The corrected form keeps full accuracy at l = 1e-9; the printed form does not.

    Reference: the printed form with the errata (an independent code path) at
    moderate lengths, where its O(l) cancellation costs only ~1e-16/l, then
    extrapolated to l = 1e-9 by a quadratic in l (the accelerations are smooth
    in l; the extrapolation error is O(l^3) of the sample lengths).
    """
    rng = np.random.default_rng(11)
    mu = np.array([0.2, 0.3])
    q = np.array([0.05, 0.3, -0.2, 0.7, 2.5, 1.3, 1.9])
    qd = np.array([0.1, 1.0, 0.05, 25.0, 24.0, 0.4, -0.2])
    lam = np.array([-0.3, 0.2])  # exponential law: l' = lam l, l'' = lam^2 l

    def acc(l_scale, equations):
        l = l_scale * np.array([1.0, 1.3])
        return eom.accelerations(q, qd, l, lam * l, lam**2 * l, mu, equations=equations)

    ls = np.array([1e-4, 2e-4, 4e-4])
    samples = np.array([acc(s, "paper-errata") for s in ls])
    target = 1e-9
    coeffs = np.polyfit(ls, samples, 2)
    reference = np.array([np.polyval(coeffs[:, k], target) for k in range(samples.shape[1])])
    ours = acc(target, "corrected")
    tether = slice(3, None)
    rel = np.abs(ours[tether] - reference[tether]) / np.abs(reference[tether]).max()
    assert rel.max() < 1e-10
    naive = acc(target, "paper-errata")
    rel_naive = np.abs(naive[tether] - reference[tether]) / np.abs(reference[tether]).max()
    assert rel_naive.max() > 100 * rel.max()  # the cancellation the notes warn about
    del rng


def test_tension_of_a_spinning_tether_closed_form():
    """Rigid rotation in the plane at spin w (units of n): tension ~ (1 + w)^2 l.

    For a light tether (mu -> 0) far from any gravity gradient the tension per
    unit mass is the centripetal acceleration of the inertial spin (1 + w):
    T = (1 + w)^2 l, plus O(l) tidal corrections of order 3 l; at w = 100 the
    tidal part is < 0.1 % of the total.
    """
    w = 100.0
    l = np.array([1e-7])
    mu = np.array([1e-6])
    q = np.array([0.0, 0.0, 0.0, 0.3, np.pi / 2])
    qd = np.array([0.0, 0.0, 0.0, w, 0.0])
    t = eom.tensions(q, qd, l, [0.0], [0.0], mu)
    np.testing.assert_allclose(t, (1 + w) ** 2 * l, rtol=1e-3)


def test_tension_newton_conversion():
    from tether_gym.physics.units import ACCELERATION_UNIT_M_S2

    np.testing.assert_allclose(eom.tensions_newton([2.0], [100.0]), 200.0 * ACCELERATION_UNIT_M_S2)
    assert eom.is_slack([-1e-9, 0.0, 1e-9]).tolist() == [True, True, False]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mass_ratios=[-0.1, 0.2]), "mass_ratios"),
        (dict(mass_ratios=[0.0, 0.2]), "mass_ratios"),
        (dict(mass_ratios=[0.6, 0.5]), "mass_ratios"),
        (dict(mass_ratios=[]), "N = 0"),
        (dict(l=[0.01, -0.01]), "tether lengths"),
        (dict(l=[0.01, 0.0]), "tether lengths"),
        (dict(q=[0.0, np.nan, 0, 0, np.pi, 1.5, 1.6]), "q must be finite"),
        (dict(qd=[0.0, np.inf, 0, 0, 0, 0, 0]), "qd must be finite"),
        (dict(ld=[0.0, np.nan]), "ld must be finite"),
        (dict(parent_force=[0.0, 1.0]), "parent_force"),
        (dict(equations="nope"), "equations"),
        (dict(q=[0.0, 0, 0, 0, np.pi, 0.0, 1.6]), "phi"),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(kwargs, match):
    args = dict(q=[0.0, 0, 0, 0, np.pi, 1.5, 1.6], qd=np.zeros(7), l=[0.01, 0.01], ld=[0.0, 0.0],
                ldd=[0.0, 0.0], mass_ratios=[0.3, 0.3])
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        eom.accelerations(**args)


def test_masses_in_kg_to_ratios():
    np.testing.assert_allclose(eom.mass_ratios_from_masses(100.0, [100.0, 100.0]), [1 / 3, 1 / 3])
    with pytest.raises(ValueError, match="parent_mass_kg"):
        eom.mass_ratios_from_masses(0.0, [1.0])
    with pytest.raises(ValueError, match="sub_masses_kg"):
        eom.mass_ratios_from_masses(1.0, [1.0, -2.0])


def test_pack_unpack_roundtrip_and_internal_rhs_has_no_pole():
    rng = np.random.default_rng(5)
    q, qd, l, ld, ldd, mu, fp = random_case(rng, 3)
    y = eom.pack_state(q, qd)
    q2, qd2 = eom.unpack_state(y)
    np.testing.assert_allclose(np.cos(q2 - q), 1.0, atol=1e-14)
    np.testing.assert_allclose(qd2, qd, rtol=1e-12, atol=1e-12)
    # a tether exactly along +z (phi = 0): the internal form is regular there
    q[3 + 3] = 0.0
    y = eom.pack_state(q, qd)
    dy, tens = eom.internal_rhs(y, l, ld, ldd, mu, fp)
    assert np.all(np.isfinite(dy)) and np.all(np.isfinite(tens))
    with pytest.raises(ValueError, match="pole"):
        eom.accelerations(q, qd, l, ld, ldd, mu)
    # and the printed equations there report the singularity instead of NaN
    with pytest.raises(FloatingPointError, match="status 1"):
        eom.internal_rhs(y, l, ld, ldd, mu, fp, equations="paper")


def test_thrust_across_the_line_scissors_the_pair_at_the_parents_acceleration():
    """Issue 14: a parent thrust F across the line of a collinear pair turns the two tethers
    oppositely, theta_i'' = -a . e_theta,i / l_i with a = F / m_P, the *parent's* mass (the
    tension, along the line, does not resist it).  At 1e-7 N on a 100 kg parent (300 kg in
    all) and 200 m that is 2.17 n per day per tether, not the 0.72 n/day that a = F / m (the
    total mass) would give.  Checked on the full corrected equations as the difference of the
    angular accelerations with and without the thrust, at rest on the x axis (e_theta = +-y)."""
    from tether_gym.physics import units

    force_n, m_parent, m_sub, length_m = 1e-7, 100.0, 100.0, 200.0
    total = m_parent + 2 * m_sub
    mu = np.array([m_sub, m_sub]) / total
    l_nd = np.full(2, units.m_to_nd(length_m))
    q = np.array([0.0, 0.0, 0.0, 0.0, np.pi, np.pi / 2, np.pi / 2])
    qd = np.zeros(7)
    qd[3:5] = 10.0  # spinning at 10 n; the thrust's effect is additive
    z = np.zeros(2)
    fp = np.array([0.0, units.force_newton_to_nd(force_n, total), 0.0])  # along +y
    base = eom.accelerations(q, qd, l_nd, z, z, mu)
    pushed = eom.accelerations(q, qd, l_nd, z, z, mu, parent_force=fp)
    dtheta_dd = pushed[3:5] - base[3:5]  # rad / tau^2
    per_day = dtheta_dd * units.days_to_tau(1.0)  # change of theta' [n] per day
    a_parent = force_n / m_parent  # m/s^2
    closed_form = a_parent / length_m / units.N_RAD_S * 86_400.0  # [n per day]
    assert closed_form == pytest.approx(2.17, abs=0.01)
    # e_theta of tether 1 (theta = 0) is +y, of tether 2 (theta = pi) is -y
    np.testing.assert_allclose(per_day, [-closed_form, closed_form], rtol=1e-6)
