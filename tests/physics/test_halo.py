"""Tests of tether_gym.physics.halo: Hill L2 dynamics, halo correction, Table 1, references."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import eval_legendre

from tether_gym.physics import halo, units

RTOL, ATOL = 1e-13, 1e-15


def _propagate(state, t_end, t_eval=None):
    sol = solve_ivp(
        halo.hill_rhs, (0.0, t_end), state, method="DOP853", rtol=RTOL, atol=ATOL, t_eval=t_eval
    )
    return sol.y.T


# --------------------------------------------------------------------------------------------
# Equations of motion
# --------------------------------------------------------------------------------------------
def test_potential_matches_richardson_expansion():
    """c2 = 4, c_n = 3 (-1)^n: the Hill potential equals Richardson's Legendre series."""
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.25, 0.25, size=(20, 3))
    for x, y, z in pts:
        rho = math.sqrt(x * x + y * y + z * z)
        big_r = math.sqrt((1 + x) ** 2 + y * y + z * z)
        exact = 1.5 * (1 + x) ** 2 - 0.5 * z * z + 3.0 / big_r
        c2 = 4.0
        series = 4.5 + 0.5 * (1 + 2 * c2) * x * x - 0.5 * (c2 - 1) * y * y - 0.5 * c2 * z * z
        series += sum(3.0 * (-1) ** n * rho**n * eval_legendre(n, x / rho) for n in range(3, 80))
        assert series == pytest.approx(exact, abs=1e-13)


def test_l2_is_equilibrium_and_linear_eigenvalues_closed_form():
    assert np.allclose(halo.hill_rhs(0.0, np.zeros(6)), 0.0, atol=1e-15)
    eigs = np.linalg.eigvals(halo.hill_jacobian(np.zeros(6)))
    expected = halo.l2_linear_eigenvalues()
    key = lambda v: (round(v.real, 8), round(v.imag, 8))  # noqa: E731
    assert np.allclose(sorted(eigs, key=key), sorted(expected, key=key), atol=1e-12)
    assert expected[0] == pytest.approx(math.sqrt(1 + math.sqrt(28)))
    assert expected[2].imag == pytest.approx(math.sqrt(math.sqrt(28) - 1))
    assert expected[4].imag == 2.0


def test_stm_matches_finite_differences():
    s0 = np.array([-0.18, 0.02, 0.12, 0.01, 1.02, -0.03])
    t_end = 1.3
    full = solve_ivp(
        halo.hill_variational_rhs,
        (0.0, t_end),
        np.concatenate([s0, np.eye(6).ravel()]),
        method="DOP853",
        rtol=RTOL,
        atol=ATOL,
    )
    stm = full.y[6:, -1].reshape(6, 6)
    h = 1e-6
    fd = np.empty((6, 6))
    for j in range(6):
        dp, dm = s0.copy(), s0.copy()
        dp[j] += h
        dm[j] -= h
        fd[:, j] = (_propagate(dp, t_end)[-1] - _propagate(dm, t_end)[-1]) / (2 * h)
    assert np.allclose(stm, fd, rtol=1e-6, atol=1e-6 * np.abs(stm).max())
    assert np.allclose(full.y[:6, -1], _propagate(s0, t_end)[-1], atol=1e-12)


def test_jacobian_matches_finite_differences():
    s0 = np.array([-0.3, 0.4, 0.2, 0.5, 1.1, -0.2])
    h = 1e-6
    fd = np.column_stack(
        [(halo.hill_rhs(0, s0 + h * e) - halo.hill_rhs(0, s0 - h * e)) / (2 * h) for e in np.eye(6)]
    )
    assert np.allclose(halo.hill_jacobian(s0), fd, atol=1e-8)


# --------------------------------------------------------------------------------------------
# Paper orbits
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(halo.PAPER_HALOS))
def test_paper_orbits_reproduced(name):
    printed = halo.PAPER_HALOS[name]
    orbit = halo.paper_orbit(name)
    assert orbit.z0 == printed.z0  # held fixed
    assert abs(orbit.x0 - printed.x0) < 1e-6
    assert abs(orbit.vy0 - printed.vy0) < 1e-6
    assert abs(orbit.period_days - printed.period_days) < 0.01
    assert orbit.residual < 1e-12
    assert orbit.family == ("northern" if printed.z0 > 0 else "southern")


@pytest.mark.parametrize("printed", halo.TABLE1, ids=lambda p: p.name)
def test_table1_every_printed_digit(printed):
    """Table 1 rounds the corrected orbit: x0, vy0 to 6 decimals, T to 3 decimals of a day."""
    orbit = halo.paper_orbit(printed.name)
    assert round(orbit.x0, 6) == pytest.approx(printed.x0, abs=1e-12)
    assert round(orbit.vy0, 6) == pytest.approx(printed.vy0, abs=1e-12)
    assert round(orbit.period_days, 3) == pytest.approx(printed.period_days, abs=1e-9)


def test_genesis_period_printed_truncated():
    """The Genesis orbit's printed 178.85 d is 0.0086 d short of the corrected period."""
    orbit = halo.paper_orbit("genesis_north")
    assert orbit.period_days == pytest.approx(178.8586, abs=1e-4)
    assert round(orbit.x0, 6) == halo.GENESIS_NORTH.x0
    assert round(orbit.vy0, 6) == halo.GENESIS_NORTH.vy0


def test_genesis_north_south_mirror():
    north, south = halo.paper_orbit("genesis_north"), halo.paper_orbit("genesis_south")
    assert north.z0 > 0 > south.z0
    assert south.z0 == -north.z0
    assert south.x0 == pytest.approx(north.x0, abs=1e-13)
    assert south.vy0 == pytest.approx(north.vy0, abs=1e-13)
    assert south.period == pytest.approx(north.period, abs=1e-13)
    assert south.az_km == pytest.approx(north.az_km, rel=1e-10)
    mirrored = north.mirrored()
    assert np.allclose(
        mirrored.monodromy, south.monodromy, rtol=1e-7, atol=1e-7 * np.abs(south.monodromy).max()
    )


def test_table1_labels_are_nominal():
    """The A_z labels of Table 1 are not the true max |z| (which is at the far crossing)."""
    for printed in halo.TABLE1:
        orbit = halo.paper_orbit(printed.name)
        assert abs(orbit.az_km - printed.az_km_nominal) > 10_000.0
        assert orbit.az_km == pytest.approx(units.nd_to_km(abs(orbit.z_half)), rel=1e-9)
        assert orbit.az_km > units.nd_to_km(abs(orbit.z0))


# --------------------------------------------------------------------------------------------
# Monodromy
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name", ["table1_200000", "table1_400000", "table1_600000", "genesis_north"]
)
def test_monodromy_symplectic_structure(name):
    orbit = halo.paper_orbit(name)
    eigs = orbit.eigenvalues
    assert abs(np.prod(eigs) - 1.0) < 1e-6
    assert np.linalg.det(orbit.monodromy) == pytest.approx(1.0, abs=1e-6)
    lam = eigs[0]
    assert abs(lam.imag) < 1e-9 and 1e2 < lam.real < 1e4
    assert np.any(np.abs(eigs * lam - 1.0) < 1e-6)  # reciprocal 1/lambda
    assert np.sum(np.abs(eigs - 1.0) < 1e-4) == 2  # trivial pair (periodicity, energy)
    centre = [e for e in eigs if abs(e - 1.0) >= 1e-4 and abs(abs(e) - 1.0) < 1e-6]
    assert len(centre) == 2 and abs(centre[0] - np.conj(centre[1])) < 1e-9
    # Full-period STM agrees with the half-period symmetric formula M = G Phi^-1 G Phi.
    _, _, phi, _ = halo._half_period_arc(orbit.x0, orbit.z0, orbit.vy0, RTOL, ATOL, 6.0)
    g = np.diag(halo.SYMMETRY)
    m_sym = g @ np.linalg.inv(phi) @ g @ phi
    assert np.allclose(m_sym, orbit.monodromy, atol=1e-9 * np.abs(orbit.monodromy).max())


# --------------------------------------------------------------------------------------------
# Richardson guess and the A_z family
# --------------------------------------------------------------------------------------------
def test_richardson_coefficients_hill_l2():
    rc = halo.richardson_coefficients()
    assert (rc.c2, rc.c3, rc.c4) == (4.0, -3.0, 3.0)
    assert rc.lam == pytest.approx(math.sqrt(math.sqrt(28) - 1))
    assert rc.k == pytest.approx(2 * rc.lam / (rc.lam**2 + 1 - rc.c2))  # two forms agree
    assert rc.lam**4 + (rc.c2 - 2) * rc.lam**2 - (rc.c2 - 1) * (1 + 2 * rc.c2) == (
        pytest.approx(0.0, abs=1e-12)
    )
    # Minimum halo (A_z -> 0): A_x = sqrt(-Delta/l1) ~ 206,000 km (paper: ~200,000 km).
    assert units.nd_to_km(math.sqrt(-rc.delta / rc.l1)) == pytest.approx(206_010, abs=10)


def test_richardson_guess_state_consistent():
    g = halo.richardson_guess(250e3, "southern")
    s0 = g.state_at(0.0)
    assert np.allclose(s0, [g.x0, 0.0, g.z0, 0.0, g.vy0, 0.0], atol=1e-15)
    assert g.z0 < 0 and g.x0 < 0 and g.vy0 > 0
    # The third-order state is periodic with the third-order period.
    assert np.allclose(g.state_at(g.period), s0, atol=1e-12)
    assert g.state_at(np.linspace(0, 1, 7)).shape == (7, 6)


@pytest.mark.parametrize("family", ["northern", "southern"])
@pytest.mark.parametrize("az_km", [150e3, 300e3, 500e3, 800e3])
def test_halo_orbit_from_richardson_converges(az_km, family):
    orbit = halo.halo_orbit(az_km, family)
    guess = halo.richardson_guess(az_km, family)
    assert orbit.z0 == guess.z0
    assert orbit.family == family
    assert (orbit.z0 > 0) == (family == "northern")
    assert orbit.x0 < 0 and orbit.vy0 > 0
    assert orbit.residual < 1e-12
    assert orbit.period == pytest.approx(guess.period, rel=0.02)
    end = _propagate(orbit.initial_state, orbit.period)[-1]
    assert np.max(np.abs(end - orbit.initial_state)) < 1e-8


def test_halo_orbit_southern_mirrors_northern():
    north, south = halo.halo_orbit(300e3, "northern"), halo.halo_orbit(300e3, "southern")
    assert south.z0 == -north.z0
    assert south.x0 == pytest.approx(north.x0, abs=1e-12)
    assert south.vy0 == pytest.approx(north.vy0, abs=1e-12)
    assert south.period == pytest.approx(north.period, abs=1e-12)


def test_richardson_is_close_to_corrected_orbit():
    orbit, guess = halo.halo_orbit(200e3), halo.richardson_guess(200e3)
    assert abs(orbit.x0 - guess.x0) < 0.01
    assert abs(orbit.vy0 - guess.vy0) < 0.02
    assert orbit.period == pytest.approx(guess.period, rel=2e-3)


def test_continue_family_reaches_table1_row():
    start = halo.paper_orbit("table1_200000")
    target = halo.paper_orbit("table1_400000")
    family = halo.continue_family(start, [0.15, 0.2, target.z0])
    assert [o.z0 for o in family] == [0.15, 0.2, target.z0]
    assert family[-1].x0 == pytest.approx(target.x0, abs=1e-10)
    assert family[-1].vy0 == pytest.approx(target.vy0, abs=1e-10)
    assert family[-1].period == pytest.approx(target.period, abs=1e-10)
    periods = [o.period for o in family]
    assert periods == sorted(periods, reverse=True)  # period shrinks as z0 grows


def test_energy_conserved_on_orbit():
    ref = halo.reference_halo("table1_400000")
    h = halo.hill_energy(ref.states)
    assert np.ptp(h) < 1e-11
    assert ref.orbit.jacobi_energy == pytest.approx(h[0], abs=1e-14)


# --------------------------------------------------------------------------------------------
# Reference trajectory
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["table1_200000", "table1_600000"])
def test_reference_interpolation_accuracy(name):
    ref = halo.reference_halo(name)
    orbit = ref.orbit
    n = ref.n_samples
    # Midpoints between samples are the worst case of the Hermite interpolant.
    phases = (np.arange(0, n // 2, 7) + 0.5) / n
    sol = solve_ivp(
        halo.hill_rhs,
        (0.0, orbit.half_period),
        orbit.initial_state,
        method="DOP853",
        rtol=RTOL,
        atol=ATOL,
        dense_output=True,
    )
    direct = sol.sol(phases * orbit.period).T
    err = np.abs(ref.state_at_phase(phases) - direct)
    assert err[:, :3].max() < 1e-9
    assert err[:, 3:].max() < 1e-9
    # Second half, against a straight propagation over the whole period.
    phases2 = np.linspace(0.5, 0.999, 37)
    direct2 = _propagate(orbit.initial_state, orbit.period, t_eval=phases2 * orbit.period)
    assert np.abs(ref.state_at_phase(phases2) - direct2).max() < 1e-9


def test_reference_periodic_and_vectorised():
    ref = halo.reference_halo("genesis_south")
    assert np.array_equal(ref.state_at_phase(0.0), ref.state_at_phase(1.0))
    assert np.array_equal(ref.state_at_phase(0.0), ref.orbit.initial_state)
    assert np.allclose(ref.state_at_phase(-0.25), ref.state_at_phase(0.75), atol=1e-15)
    assert ref.state_at_phase(np.zeros((4, 3))).shape == (4, 3, 6)
    tau = np.linspace(0, 3 * ref.period, 11)
    assert np.allclose(ref.state_at_time(tau + ref.period), ref.state_at_time(tau), atol=1e-12)
    # Symmetry about the x-z plane: s(T - t) = G s(t).
    ph = np.linspace(0.0, 0.5, 9)
    assert np.allclose(
        ref.state_at_phase(1.0 - ph), ref.state_at_phase(ph) * halo.SYMMETRY, atol=1e-12
    )


def test_reference_deviation_of_itself_is_zero():
    ref = halo.reference_halo("table1_400000")
    t0 = 0.37
    tau = np.linspace(-2.0, 9.0, 50)
    states = ref.state_at_time(tau, t0)
    assert np.abs(ref.deviation(states, tau, t0)).max() < 1e-14
    assert np.max(ref.position_deviation_km(states, tau, t0)) < 1e-6
    # A known offset is returned as it is (same time phase, not nearest point).
    offset = np.array([1e-5, -2e-5, 3e-5, 0.0, 1e-6, 0.0])
    assert np.allclose(ref.deviation(states + offset, tau, t0), offset, atol=1e-14)


def test_reference_closest_phase():
    ref = halo.reference_halo("table1_200000")
    phases = np.array([0.0, 0.1234567, 0.5, 0.987654])
    found = ref.closest_phase(ref.state_at_phase(phases)[:, :3])
    assert np.allclose(found, phases, atol=1e-9)
    single = ref.closest_phase(ref.state_at_phase(0.3)[:3] + np.array([0.0, 0.0, 1e-4]))
    assert isinstance(single, float) and abs(single - 0.3) < 1e-3


def test_caching_returns_same_objects():
    assert halo.paper_orbit("table1_200000") is halo.paper_orbit("table1_200000")
    assert halo.halo_orbit(300e3, "northern") is halo.halo_orbit(300e3, "northern")
    ref = halo.reference_halo("table1_200000")
    assert halo.reference_halo("table1_200000") is ref
    assert halo.reference_halo(halo.paper_orbit("table1_200000")) is ref


def test_orbit_is_frozen():
    orbit = halo.paper_orbit("table1_200000")
    with pytest.raises(dataclasses.FrozenInstanceError):
        orbit.x0 = 0.0
    with pytest.raises(ValueError):
        orbit.monodromy[0, 0] = 0.0
    assert hash(orbit) == hash(halo.paper_orbit("table1_200000"))


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(x0=math.nan, z0=0.1, vy0=1.0), "x0"),
        (dict(x0=-0.18, z0=math.inf, vy0=1.0), "z0"),
        (dict(x0=-0.18, z0=0.1, vy0=math.nan), "vy0"),
        (dict(x0=-0.18, z0=0.1, vy0=1.0, tol=-1.0), "tol"),
        (dict(x0=-0.18, z0=0.1, vy0=1.0, max_iter=0), "max_iter"),
    ],
)
def test_correct_halo_rejects_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        halo.correct_halo(**kwargs)


def test_correct_halo_reports_non_convergence():
    with pytest.raises(RuntimeError, match="did not converge"):
        halo.correct_halo(-0.18, 0.12, 1.0, max_iter=2, tol=1e-15)


@pytest.mark.parametrize("az_km", [50e3, 2e6, math.nan, math.inf])
def test_halo_orbit_rejects_bad_amplitude(az_km):
    with pytest.raises(ValueError, match="az_km"):
        halo.halo_orbit(az_km)


def test_bad_family_and_name():
    with pytest.raises(ValueError, match="family"):
        halo.halo_orbit(200e3, "eastern")
    with pytest.raises(ValueError, match="family"):
        halo.richardson_guess(200e3, "north")
    with pytest.raises(ValueError, match="name"):
        halo.paper_orbit("table1_300000")
    with pytest.raises(ValueError, match="n_samples"):
        halo.ReferenceHalo(halo.paper_orbit("table1_200000"), n_samples=101)


# --------------------------------------------------------------------------------------------
# Slow: the whole A_z range
# --------------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("family", ["northern", "southern"])
def test_halo_orbit_whole_range(family):
    previous = None
    for az_km in np.arange(halo.AZ_KM_RANGE[0], halo.AZ_KM_RANGE[1] + 1.0, 25e3):
        orbit = halo.halo_orbit(float(az_km), family)
        assert orbit.residual < 1e-12
        end = _propagate(orbit.initial_state, orbit.period)[-1]
        assert np.max(np.abs(end - orbit.initial_state)) < 1e-8
        if previous is not None:  # one smooth family: z0 up, x0 down, period down
            assert abs(orbit.z0) > abs(previous.z0)
            assert orbit.x0 < previous.x0
            assert orbit.period < previous.period
        previous = orbit


# --------------------------------------------------------------------------------------------
# The unstable mode's coordinate c = w(t) . (s - s_ref(t))
# --------------------------------------------------------------------------------------------
def test_unstable_mode_rate_is_the_monodromy_eigenvalue_and_w_is_periodic():
    ref = halo.reference_halo("genesis_south")
    mode = ref.unstable_mode
    # the orbit's monodromy comes from its own full-period integration (_build_orbit)
    assert mode.rate * ref.period == pytest.approx(math.log(ref.orbit.largest_eigenvalue),
                                                   rel=1e-9)
    w0 = mode.vectors[0]
    # left eigenvector of that monodromy: w0 M = lambda w0
    lam = ref.orbit.largest_eigenvalue
    assert np.abs(w0 @ ref.orbit.monodromy - lam * w0).max() < 1e-6 * lam * np.abs(w0).max()
    # carried once around the orbit it comes back to itself: the last propagated row (one
    # sample before w(T) = w0) is as close to w0 as neighbouring samples are to each other
    step = np.abs(np.diff(mode.vectors[:64], axis=0)).max()
    assert np.abs(mode.vectors[-2] - w0).max() < 2.0 * step
    assert w0[0] == 1.0


def test_unstable_mode_coordinate_grows_at_its_rate_along_the_nonlinear_flow():
    """A small deviation propagated with the full nonlinear Hill flow: c(t) = c(0) e^{rate t}
    while the components along the other modes stay bounded or decay."""
    ref = halo.reference_halo("genesis_south")
    mode = ref.unstable_mode
    rng = np.random.default_rng(3)
    dev0 = np.concatenate([rng.uniform(-1, 1, 3) * units.km_to_nd(0.3),
                           rng.uniform(-1, 1, 3) * units.m_s_to_nd(3e-5)])
    phase0 = 0.3
    t0 = phase0 * ref.period
    s0 = ref.state_at_phase(phase0) + dev0
    times = t0 + np.linspace(0.0, 0.5 * ref.period, 9)
    sol = solve_ivp(halo.hill_rhs, (times[0], times[-1]), s0, method="DOP853", rtol=1e-12,
                    atol=1e-15, t_eval=times)
    c = [mode.at_phase(t / ref.period) @ (sol.y[:, k] - ref.state_at_time(t))
         for k, t in enumerate(times)]
    predicted = c[0] * np.exp(mode.rate * (times - t0))
    # half a period: x e^{1.8}; linearisation error ~ |dev|^2 / |dev| of the orbit's size
    assert np.allclose(c, predicted, rtol=2e-3)


def test_l2_unstable_mode_closed_form():
    mode = halo.l2_unstable_mode()
    assert mode.rate == pytest.approx(math.sqrt(1.0 + math.sqrt(28.0)), rel=1e-12)
    # a left eigenvector of the Jacobian at L2
    jac = halo.hill_jacobian(np.zeros(6))
    w = mode.vectors[0]
    assert np.abs(w @ jac - mode.rate * w).max() < 1e-12
