"""Tidal spin pumping (issue 14, part 1): the gain of a length modulated at twice its angle,
derived in tether_gym/physics/pumping.py, against the physics core."""

from __future__ import annotations

import math

import pytest

from tether_gym.physics import halo, pumping


def test_closed_form_and_its_limits():
    # (2 Omega - 1)/(Omega - 1): the dwell-time factor on the over-angle 6 e l_s^2
    assert pumping.gain_closed_form(6.0) == pytest.approx(11.0 / 5.0)
    assert pumping.gain_closed_form(1e9) == pytest.approx(2.0, rel=1e-8)
    assert pumping.gain_closed_form(10.0, g=6.0) == pytest.approx(0.5 * 19.0 / 9.0)
    with pytest.raises(ValueError, match="omega"):
        pumping.gain_closed_form(1.0)


def test_pendulum_quadrature_tends_to_the_closed_form_at_high_spin():
    """The quadrature is an independent route to the same first-order gain: where the
    pendulum's own swing is negligible (theta' >> sqrt(12)) the two agree."""
    for omega in (300.0, 1000.0):
        assert pumping.gain_pendulum(omega) == pytest.approx(pumping.gain_closed_form(omega),
                                                             rel=2e-4)
    # at low spin the swing matters: 1.91 against the closed form's 2.2 at Omega = 6
    assert pumping.gain_pendulum(6.0) < 0.9 * pumping.gain_closed_form(6.0)
    with pytest.raises(ValueError, match="rotate through the tidal axis"):
        pumping.gain_pendulum(4.0)


def test_genesis_halo_tidal_factor():
    """Issue 14's independent numbers: on the southern Genesis halo U_xx - U_yy averages
    0.836 of its L2 value and ranges over 0.61-1.54 of it."""
    mean, lo, hi = pumping.orbit_g_factor("genesis_south")
    assert mean == pytest.approx(0.836, abs=0.001)
    assert lo == pytest.approx(0.61, abs=0.01) and hi == pytest.approx(1.54, abs=0.01)
    # so the gain there is 1.67-1.78 x the over-angle 6 e for Omega from 9 up
    assert mean * pumping.gain_closed_form(9.0) == pytest.approx(1.78, abs=0.01)
    assert mean * pumping.gain_closed_form(1e9) == pytest.approx(1.67, abs=0.01)


@pytest.mark.parametrize("omega", [6.0, 30.0])
def test_core_pumps_at_the_pendulum_gain_at_l2(omega):
    m = pumping.measure_gain(omega, n_eval=4001)
    assert m.mean_g_factor == pytest.approx(1.0, abs=1e-3)
    assert m.measured == pytest.approx(m.pendulum, rel=0.05)
    # about twice the over-angle "6 e l_s^2 per tau" the docs used to give
    assert 1.8 < m.measured < 2.1


@pytest.mark.slow
@pytest.mark.parametrize("omega", [6.0, 8.0, 10.0, 20.0, 100.0])
def test_core_pumps_at_the_pendulum_gain_at_l2_sweep(omega):
    m = pumping.measure_gain(omega)
    assert m.measured == pytest.approx(m.pendulum, rel=0.05)
    if omega >= 10.0:  # the closed form holds once the pendulum's swing is small
        assert m.measured == pytest.approx(m.closed_form, rel=0.05)


@pytest.mark.slow
def test_core_pumps_at_the_local_gain_on_the_halo_at_high_spin():
    """On the halo, Omega = 100 over two periods: the gain with the halo's own tidal factor
    (0.836 x (2 Omega - 1)/(Omega - 1) = 1.68), not L2's 2.01."""
    orbit = halo.paper_orbit("genesis_south")
    m = pumping.measure_gain(100.0, parent_state=orbit.initial_state,
                             window_tau=2 * orbit.period)
    assert m.mean_g_factor == pytest.approx(0.836, abs=0.01)
    assert m.measured == pytest.approx(m.pendulum, rel=0.05)
    assert math.isclose(m.pendulum, m.closed_form, rel_tol=0.01)


def test_action_factor_is_the_derivative_of_the_action():
    """dJ/dh_0 against a central difference of the pendulum's action J(w) = (1/pi)
    int sqrt(w^2 - g sin^2 theta) dtheta (an independent quadrature): 1 without tides."""
    from scipy.integrate import quad

    def action(w, g):
        return quad(lambda th: math.sqrt(w * w - g * math.sin(th) ** 2), 0.0, math.pi,
                    epsabs=1e-14)[0] / math.pi

    for omega, g in ((6.0, 12.0), (10.0, 12.0), (30.0, 10.0)):
        w, dw = omega - 1.0, 1e-5
        numeric = (action(w + dw, g) - action(w - dw, g)) / (2.0 * dw)
        assert pumping.action_factor(omega, g) == pytest.approx(numeric, rel=1e-7)
    assert pumping.action_factor(30.0, 0.0) == pytest.approx(1.0, rel=1e-12)
    assert pumping.action_factor(30.0) == pytest.approx(1.003, abs=0.001)


@pytest.mark.slow  # default suite: about 2 minutes
def test_core_pumps_the_action_at_the_local_gain_on_the_halo():
    """On the southern Genesis halo at Omega = 30, two periods from apogee: the core's action
    grows at the window mean of gain_pendulum x action_factor with the local U_xx - U_yy
    (1.70, against L2's 2.04), within 1 %; at L2 the same procedure within 1 % at Omega = 6.
    (The stroboscope at the unpumped run's theta_0 = k pi reads 14 % low here.)"""
    orbit = halo.paper_orbit("genesis_south")
    m = pumping.measure_gain_action(30.0, orbit)
    assert m.pendulum == pytest.approx(1.70, abs=0.01)
    assert m.measured == pytest.approx(m.pendulum, rel=0.01)
    l2 = pumping.measure_gain_action(6.0, None, window_tau=3.0)
    assert l2.measured == pytest.approx(l2.pendulum, rel=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("omega", [20.0, 100.0])
def test_core_pumps_the_action_at_the_local_gain_on_the_halo_slow(omega):
    orbit = halo.paper_orbit("genesis_south")
    m = pumping.measure_gain_action(omega, orbit)
    assert m.measured == pytest.approx(m.pendulum, rel=0.01)


@pytest.mark.slow
def test_no_steady_gain_on_the_halo_at_low_spin():
    """Why the halo's gain is predicted only from Omega ~ 20 (docs/physics.md): at Omega = 30
    one period of the southern Genesis halo gives the window mean of gain_pendulum x
    action_factor whether the window starts at apogee or at perigee (within 2 %); at Omega = 8
    the response is still first order in e (the same to 1e-4 for e = 1e-4 and 1e-5), but the
    two windows differ by more than 15 % of the prediction: a linear response that is not a
    steady rate, so no first-order gain exists there to be matched."""
    orbit = halo.paper_orbit("genesis_south")
    for phase in (0.5, 0.0):  # apogee, perigee
        m = pumping.measure_gain_action(30.0, orbit, periods=1.0, start_phase=phase)
        assert m.measured == pytest.approx(m.pendulum, rel=0.02)
    ratios = {}
    for phase in (0.5, 0.0):
        r = [pumping.measure_gain_action(8.0, orbit, periods=1.0, start_phase=phase, depth=e)
             for e in (1e-4, 1e-5)]
        assert r[0].measured == pytest.approx(r[1].measured, rel=1e-4)
        ratios[phase] = r[0].measured / r[0].pendulum
    assert abs(ratios[0.5] - ratios[0.0]) > 0.15
