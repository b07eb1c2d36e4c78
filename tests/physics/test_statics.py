"""Static formations at L2 (Sec. III): equilibrium, closed forms, normal modes."""

import numpy as np
import pytest

from tether_gym.physics import eom, statics, units


def test_symmetric_equilibrium_matches_eq23():
    # Eq. (23) is right as printed (physics notes); it neglects O(x_e^2) terms and
    # the O(l^3) quadrupole corrections, so agreement is to ~l relative.
    for length_km in (100.0, 1000.0):
        l = np.full(2, units.km_to_nd(length_km))
        mu = [1 / 3, 1 / 3]
        xe = statics.equilibrium(l, mu)
        closed = statics.x_e_closed_form(l, mu, "symmetric")
        assert xe > 0  # the parent sits on the far side of L2 (paper, after Eq. 23)
        assert xe == pytest.approx(closed, rel=5 * l[0])
        # all accelerations vanish at the equilibrium, tethers taut
        q = statics.equilibrium_q(xe, 2)
        acc = eom.accelerations(q, np.zeros_like(q), l, np.zeros(2), np.zeros(2), mu)
        assert np.max(np.abs(acc[:3])) < 1e-14
        assert np.max(np.abs(acc[3:])) < 1e-12
        assert np.all(statics.equilibrium_tensions(l, mu) > 0)


def test_asymmetric_equilibrium_corrected_eq22_not_printed():
    l = units.km_to_nd(np.array([10.0, 30.0, 20.0]))
    mu = [0.1, 0.2, 0.15]
    xe = statics.equilibrium(l, mu)
    corrected = statics.x_e_closed_form(l, mu, "corrected")
    printed = statics.x_e_closed_form(l, mu, "printed")
    assert xe == pytest.approx(corrected, rel=1e-4)
    # the printed Eq. (22) has even the wrong sign here (its dipole term is +7/9 s l)
    assert np.sign(printed) != np.sign(xe)
    # single tether: the parent sits ~ -mu l from L2 (centre of mass near L2)
    l1 = np.array([units.km_to_nd(100.0)])
    assert statics.equilibrium(l1, [0.25]) == pytest.approx(-0.25 * l1[0], rel=2 * l1[0])


def test_normal_modes_l2_saddle_and_rigid_tether_modes():
    l = np.full(2, units.km_to_nd(10.0))
    modes = statics.normal_modes(l, [1 / 3, 1 / 3])
    saddle = np.sqrt(1 + np.sqrt(28))
    np.testing.assert_allclose(modes.real_eigenvalues, [-saddle, saddle], rtol=1e-6)
    f = modes.frequencies
    # parent: vertical 2 n and in-plane sqrt(sqrt(28) - 1) n (closed forms of Hill's L2)
    assert np.min(np.abs(f - 2.0)) < 1e-5
    assert np.min(np.abs(f - np.sqrt(np.sqrt(28) - 1))) < 1e-5
    # rigid tether modes: paper's sqrt(3 + 3 C1) ~ 3.46 n and sqrt(4 + 3 C1) ~ 3.61 n
    in_plane, out_plane = statics.rigid_tether_frequencies_paper()
    assert in_plane == pytest.approx(3.46, abs=0.01)
    assert out_plane == pytest.approx(3.61, abs=0.01)
    assert np.min(np.abs(f - in_plane)) < 1e-4
    assert np.min(np.abs(f - out_plane)) < 1e-4
    assert f.size == 6  # 2 parent + 2 x 2 tether modes (the others recoil the parent)


def test_normal_modes_count_general_formation():
    l = units.km_to_nd(np.array([10.0, 30.0, 20.0, 15.0]))
    modes = statics.normal_modes(l, [0.1, 0.2, 0.15, 0.05])
    assert modes.frequencies.size == 2 + 2 * 4
    assert modes.real_eigenvalues.size == 2


def test_statics_bad_input():
    with pytest.raises(ValueError, match="lengths"):
        statics.equilibrium([1e-3, -1e-3], [0.2, 0.2])
    with pytest.raises(ValueError, match="mass_ratios"):
        statics.normal_modes([1e-3], [0.0])
    with pytest.raises(ValueError, match="form"):
        statics.x_e_closed_form([1e-3], [0.2], "nope")


@pytest.mark.parametrize("mu", ["1/3", "1/1000"])
@pytest.mark.parametrize("length_m", [10e3, 100e3])
def test_equilibrium_matches_a_40_digit_solution(mu, length_m):
    """x_e of the symmetric N = 2 formation against an independent 40-digit root (mpmath) of
    the same equations: the x equation of the expanded potential (Eq. 8) with the tethers on
    the x axis, dV/dX = 0 for the whole formation,

        3 X - K/X^2 + sum_i mu_i [3 s_i l_i + K (2 s_i l_i / X^3 - 3 l_i^2 / X^4)] = 0,

    X = 1 + x_e, K = 1/eps^3 = 3, s_i = +-1.  Issue 14: the model used K = 1/EPS**3 =
    3 + 8.9e-16 and the direct form 3 X - K/X^2, which lose ~1e-16 absolute against an x_e of
    3e-11 (4e-6 relative at mu = 1/3, 8e-4 at 1/1000); the bound here is 1e-9."""
    import mpmath as mp  # the test extra: the 40-digit reference

    mp.mp.dps = 40
    m = mp.mpf(1) / (3 if mu == "1/3" else 1000)
    l_nd = mp.mpf(length_m) / mp.mpf(units.LENGTH_UNIT_M)

    def f(x):
        big_x = 1 + x
        out = 3 * big_x - 3 / big_x**2
        for s in (1, -1):
            out += m * (3 * s * l_nd + 3 * (2 * s * l_nd / big_x**3 - 3 * l_nd**2 / big_x**4))
        return out

    reference = mp.findroot(f, 2 * m * l_nd**2)  # Eq. 23 to first order: x_e ~ 2 mu l^2
    got = statics.equilibrium(np.full(2, units.m_to_nd(length_m)), np.full(2, float(m)))
    assert abs(got - reference) / abs(reference) < 1e-9, (got, reference)
    if mu == "1/3" and length_m == 10e3:
        assert float(reference) == pytest.approx(2.97661842185e-11, rel=1e-11)  # the issue's
