"""Tidal spin pumping by the reels: the gain, derived and measured on the core.

A tether of length l spinning in the x-y plane (phi = 90 deg) has, per unit mass, the angular
momentum h = l^2 (theta' + 1) about the parent (units of n and eps*ell).  Reeling does not
change h; the tidal field does: dh/dtau = -(g/2) l^2 sin(2 theta), g = U_xx - U_yy the
in-plane part of the gravity gradient at the parent (12 at L2, :func:`halo.hill_jacobian`).

Modulate the length at twice the angle, l = l_s (1 - e sin 2 theta), and to first order in e:

1. **Over angle** (the docs' old statement): l^2 ~ l_s^2 (1 - 2 e sin 2 theta) and the mean of
   sin^2 over theta is 1/2, so <dh/dtau>_theta = (g/2) e l_s^2 = 6 e l_s^2 at L2.
2. **Over time**, which is what counts: theta' + 1 = h / l^2, so theta' = (Omega - 1)
   + 2 e Omega sin 2 theta with Omega = h / l_s^2 (the inertial spin at l_s).  The tether
   lingers (1/theta' is larger) in the half of the cycle where it is long, which is where the
   torque adds spin.  Weighting the torque by dtau = dtheta / theta':

       <dh/dtau>_t = (g/2) e l_s^2 (2 Omega - 1)/(Omega - 1)      (:func:`gain_closed_form`)

   i.e. 6 e l_s^2 (2 Omega - 1)/(Omega - 1) at L2: 2.2x at Omega = 6, 2.11x at 10, -> 2x.
3. **The pendulum**: at low spin theta' itself swings through the cycle (its energy
   theta'^2/2 + (g/2) sin^2 theta is conserved at constant length), which (2) ignores.
   :func:`gain_pendulum` integrates dh/dtheta = -(g/2) l^2 sin 2 theta / theta' over one
   half-turn for +-e and differentiates: the exact first-order gain, 1.91x at Omega = 6.
4. **On the halo** g moves along the orbit: 0.61-1.54 of its L2 value on the southern
   Genesis halo, 0.836 on average.  The gain there is (2)-(3) with the local g.  So the
   reels pump 0.836 x (2 Omega - 1)/(Omega - 1) = 1.67-1.78 times the "6 e per tau" of (1) for
   Omega from 9 up: the ~1.7x excess the classical controller measured.

:func:`measure_gain` runs the core (scipy DOP853 through the full equations of motion) with
l = l_s (1 - e sin 2 theta_0(tau)), theta_0 the angle of the same formation at constant length,
for +e and -e, and returns the growth of the difference of their h per unit time at the
instants theta_0 = k pi (stroboscopic, so the tidal oscillation of h drops out), in units of
6 e l_s^2.  At L2 it agrees with :func:`gain_pendulum` within 2 % for Omega from 6 to 100
(``tests/physics/test_pumping.py``).  On the halo that stroboscope reads low (14 % at
Omega = 30): the pumped runs slip in phase against theta_0 and the halo's G_xy gives h a
tidal swing that the sampling does not cancel.  :func:`measure_gain_action` measures the
growth of each run's action J = <h> over a half-turn of its own angle, over whole periods
from apogee, against ``gain_pendulum x action_factor`` with the local g: within 1 % for
Omega from 20 to 100 on the Genesis halo and from 6 to 30 at L2; at Omega <= 10 on the halo
no steady first-order gain exists (docs/physics.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.interpolate import CubicHermiteSpline

from . import eom, halo, integrate, laws, units

#: U_xx - U_yy at L2 in Hill's units (9 - (-3)).
G_L2 = 12.0
#: The symmetric pair of the measurements: mass ratios of the paper's formation.
MU = np.array([1.0 / 3.0, 1.0 / 3.0])


def gain_closed_form(omega: float, g: float = G_L2) -> float:
    """Time-averaged pumping rate <dh/dtau> per e l_s^2, in units of 6 (the over-angle
    value at L2): (g/12) (2 Omega - 1)/(Omega - 1), first order in e, Omega >> sqrt(g)."""
    if not omega > 1.0:
        raise ValueError(f"omega = {omega!r}: the closed form needs an inertial spin > 1 n")
    return g / G_L2 * (2.0 * omega - 1.0) / (omega - 1.0)


def gain_pendulum(omega: float, g: float = G_L2, de: float = 1e-4) -> float:
    """The same rate, first order in e, for the rotating pendulum at its true angular speed:
    quadrature of dh/dtheta = -(g/2) l^2 sin 2 theta / theta' and dtau/dtheta = 1/theta'
    over one half-turn, l = 1 - e sin 2 theta, h(0) = Omega, central difference in e."""
    if not omega > 1.0 + math.sqrt(g):
        raise ValueError(f"omega = {omega!r}: the tether must rotate through the tidal axis "
                         f"(inertial spin above 1 + sqrt(g) = {1.0 + math.sqrt(g):.3g} n)")

    def rate(e: float) -> float:
        def f(th, y):
            l2 = (1.0 - e * math.sin(2.0 * th)) ** 2
            thd = y[0] / l2 - 1.0
            return [-0.5 * g * l2 * math.sin(2.0 * th) / thd, 1.0 / thd]

        sol = solve_ivp(f, (0.0, math.pi), [omega, 0.0], rtol=1e-12, atol=1e-14)
        return (sol.y[0, -1] - omega) / sol.y[1, -1]

    return (rate(de) - rate(-de)) / (2.0 * de) / 6.0


@dataclass(frozen=True)
class PumpingMeasurement:
    """:func:`measure_gain`'s result; rates in units of 6 e l_s^2 per tau."""

    omega: float
    measured: float  # the core
    pendulum: float  # gain_pendulum with the local g, averaged over the window
    closed_form: float  # gain_closed_form with the mean g
    mean_g_factor: float  # <U_xx - U_yy> / 12 over the window
    window_tau: float


def _pair_state(parent6, spin: float) -> np.ndarray:
    q = np.array([*parent6[:3], 0.0, math.pi, 0.5 * math.pi, 0.5 * math.pi])
    qd = np.array([*parent6[3:], spin, spin, 0.0, 0.0])
    return eom.pack_state(q, qd)


def _g_factor(positions: np.ndarray) -> np.ndarray:
    out = np.empty(len(positions))
    for k, r in enumerate(positions):
        grad = halo.hill_jacobian(np.r_[r, 0.0, 0.0, 0.0])[3:6, 0:3]
        out[k] = grad[0, 0] - grad[1, 1]
    return out


def measure_gain(omega: float, parent_state=None, depth: float = 1e-3, half_turns: int = 16,
                 window_tau: float | None = None, length_m: float = 200.0,
                 n_eval: int = 8001) -> PumpingMeasurement:
    """Pump a symmetric collinear pair (mu = 1/3 each, phi = 90 deg) with
    l = l_s (1 - e sin 2 theta_0(tau)) and measure <dh/dtau> on the core (module docstring).

    Args:
        omega: inertial spin theta' + 1 at the start [n].
        parent_state: the parent's (x, y, z, x', y', z') in Hill's units; None: at rest at L2.
        depth: e (the result is the +-e central difference, so it is first order in e).
        half_turns: window length in half-turns of theta at the initial rate (when
            ``window_tau`` is None).
        window_tau: window length [tau], e.g. two halo periods.
        length_m: l_s.
        n_eval: output samples over the window.
    """
    if not (math.isfinite(depth) and 0.0 < depth < 0.1):
        raise ValueError(f"depth = {depth!r}: allowed (0, 0.1)")
    parent6 = np.zeros(6) if parent_state is None else np.asarray(parent_state, float)
    ls = units.m_to_nd(length_m)
    tau_end = half_turns * math.pi / (omega - 1.0) if window_tau is None else float(window_tau)
    t = np.linspace(0.0, tau_end, n_eval)
    tol = {"rtol": 1e-12, "atol": 1e-15, "detect_slack": False}
    base = integrate.propagate_reference(_pair_state(parent6, omega - 1.0), (0.0, tau_end),
                                         laws.ConstantLength(np.full(2, ls)), MU, t_eval=t,
                                         **tol)
    q0, qd0 = eom.unpack_state(base.y)
    theta0 = np.unwrap(q0[:, 3])
    psi = CubicHermiteSpline(t, theta0, qd0[:, 3])
    d1, d2 = psi.derivative(), psi.derivative(2)

    def h_mean(e: float) -> np.ndarray:
        def law(tau):
            p, pd, pdd = psi(tau), d1(tau), d2(tau)
            s, c = math.sin(2.0 * p), math.cos(2.0 * p)
            return (np.full(2, ls * (1.0 - e * s)), np.full(2, -2.0 * e * ls * c * pd),
                    np.full(2, -2.0 * e * ls * (c * pdd - 2.0 * s * pd * pd)))

        tr = integrate.propagate_reference(_pair_state(parent6, omega - 1.0), (0.0, tau_end),
                                           laws.CallableLaw(law, 2), MU, t_eval=t, **tol)
        q, qd = eom.unpack_state(tr.y)
        l = ls * (1.0 - e * np.sin(2.0 * psi(t)))
        return (l[:, None] ** 2 * np.sin(q[:, 5:7]) ** 2 * (qd[:, 3:5] + 1.0)).mean(axis=1)

    diff = 0.5 * (h_mean(depth) - h_mean(-depth))
    d_spline = CubicHermiteSpline(t, diff, np.gradient(diff, t))
    turns = np.arange(int((theta0[-1] - theta0[0]) / math.pi) + 1)
    tk = np.array([psi.solve(theta0[0] + k * math.pi, extrapolate=False)[0] for k in turns])
    span = tk[-1] - tk[0]
    measured = (d_spline(tk[-1]) - d_spline(tk[0])) / span / (6.0 * depth * ls * ls)
    g = _g_factor(q0[:, :3])
    inside = (t >= tk[0]) & (t <= tk[-1])
    if np.ptp(g) < 1e-9:
        pendulum = gain_pendulum(omega, float(g.mean()))
    else:
        grid = np.linspace(g.min(), g.max(), 9)
        local = np.interp(g, grid, [gain_pendulum(omega, x) for x in grid])
        pendulum = float(np.trapezoid(local[inside], t[inside]) / span)
    mean_g = float(np.trapezoid(g[inside], t[inside]) / span / G_L2)
    return PumpingMeasurement(omega=float(omega), measured=float(measured),
                              pendulum=float(pendulum),
                              closed_form=gain_closed_form(omega, mean_g * G_L2),
                              mean_g_factor=mean_g, window_tau=float(span))


def action_factor(omega: float, g: float = G_L2) -> float:
    """dJ/dh_0 of the rotating pendulum at constant length: J = <h>_theta (the angle average
    of h over a half-turn), h_0 = h at theta = k pi; (1/pi) int_0^pi w / sqrt(w^2 - g sin^2
    theta) dtheta with w = Omega - 1 (1.003 at Omega = 30 and g = 12, 1.16 at 6)."""
    w = omega - 1.0
    if not w * w > g:
        raise ValueError(f"omega = {omega!r}: the tether must rotate through the tidal axis "
                         f"(inertial spin above 1 + sqrt(g) = {1.0 + math.sqrt(g):.3g} n)")
    return quad(lambda th: w / math.sqrt(w * w - g * math.sin(th) ** 2), 0.0, math.pi,
                epsabs=1e-13)[0] / math.pi


def _pump_law(psi, e: float, ls: float) -> laws.CallableLaw:
    """l = l_s (1 - e sin 2 psi(tau)) for both tethers, with its two derivatives."""
    d1, d2 = psi.derivative(), psi.derivative(2)

    def law(tau):
        p, pd, pdd = psi(tau), d1(tau), d2(tau)
        s, c = math.sin(2.0 * p), math.cos(2.0 * p)
        return (np.full(2, ls * (1.0 - e * s)), np.full(2, -2.0 * e * ls * c * pd),
                np.full(2, -2.0 * e * ls * (c * pdd - 2.0 * s * pd * pd)))

    return laws.CallableLaw(law, 2)


def _half_turn_mean(t, theta, h, tc: float) -> float:
    """J at ``tc``: the mean of h over theta in [theta(tc) - pi/2, theta(tc) + pi/2] (the
    run's own angle), so that the tidal oscillation of h, at 2 theta, averages out."""
    centre = float(np.interp(tc, t, theta))
    grid = np.linspace(centre - 0.5 * math.pi, centre + 0.5 * math.pi, 2001)
    return float(np.trapezoid(np.interp(grid, theta, h), grid) / math.pi)


def measure_gain_action(omega: float, orbit: halo.HaloOrbit | None = None, *,
                        depth: float = 1e-4, periods: float = 2.0, start_phase: float = 0.5,
                        window_tau: float | None = None, length_m: float = 200.0,
                        samples_per_half_turn: int = 150) -> PumpingMeasurement:
    """The pumping gain on the core from the tether's **action**, the procedure that holds on
    the halo (:func:`measure_gain`'s stroboscope at the unpumped run's theta_0 = k pi does not).

    Why: the pumped runs slip in phase against the unpumped one (by ~0.02 (e/1e-4) tau^2 rad
    at Omega = 30), and on the halo h has a tidal swing l^2 G_xy sin 2 theta / (2 theta') that
    is zero at L2.  Sampled at theta_0 = k pi that swing leaves an error first order in e,
    l^2 G_xy(t_end) dtheta / theta': -0.19 (in units of 6 e l_s^2 per tau) of the 1.70 at
    Omega = 30, -0.63 at 20.  Here instead each run's J = <h> over a half-turn of its own
    theta is taken at t_1 and t_2 = t_1 + window, the +-e difference of its growth per unit
    time is the measured rate, and the prediction is the window's time mean of
    ``gain_pendulum(Omega, g) x action_factor(Omega, g)`` with the local g = U_xx - U_yy.

    Args:
        omega: inertial spin theta' + 1 at the start [n].
        orbit: a halo (its state at ``start_phase``); None: at rest at L2 (give ``window_tau``).
        depth: e (first order by the +-e central difference).
        periods: the window in periods of the orbit (whole periods, so g ends where it began).
        start_phase: where on the orbit the window starts (0.5: apogee of the paper's halos;
            g peaks near perigee, where the endpoint errors are largest).
        window_tau: the window [tau] (instead of ``periods``; needed at L2).
        length_m: l_s.
        samples_per_half_turn: output samples per half-turn of theta.
    """
    if not (math.isfinite(depth) and 0.0 < depth < 0.1):
        raise ValueError(f"depth = {depth!r}: allowed (0, 0.1)")
    if orbit is None:
        if window_tau is None:
            raise ValueError("at L2 (orbit = None) give window_tau [tau]")
        parent6, window = np.zeros(6), float(window_tau)
    else:
        ref = halo.ReferenceHalo(orbit, 4096)
        parent6 = np.asarray(ref.state_at_phase(start_phase), float)
        window = float(window_tau) if window_tau is not None else periods * orbit.period
    ls = units.m_to_nd(length_m)
    half = math.pi / (omega - 1.0)
    t1 = 1.5 * half
    t2 = t1 + window
    tau_end = t2 + 1.5 * half
    t = np.linspace(0.0, tau_end, int(tau_end / half * samples_per_half_turn) + 1)
    tol = {"rtol": 1e-12, "atol": 1e-15, "detect_slack": False}
    start = _pair_state(parent6, omega - 1.0)
    base = integrate.propagate_reference(start, (0.0, tau_end),
                                         laws.ConstantLength(np.full(2, ls)), MU, t_eval=t,
                                         **tol)
    q0, qd0 = eom.unpack_state(base.y)
    psi = CubicHermiteSpline(t, np.unwrap(q0[:, 3]), qd0[:, 3])
    growth = {}
    for sign in (1.0, -1.0):
        run = integrate.propagate_reference(start, (0.0, tau_end),
                                            _pump_law(psi, sign * depth, ls), MU, t_eval=t,
                                            **tol)
        q, qd = eom.unpack_state(run.y)
        l = ls * (1.0 - sign * depth * np.sin(2.0 * psi(t)))
        h = (l[:, None] ** 2 * np.sin(q[:, 5:7]) ** 2 * (qd[:, 3:5] + 1.0)).mean(axis=1)
        theta = np.unwrap(q[:, 3])
        growth[sign] = _half_turn_mean(t, theta, h, t2) - _half_turn_mean(t, theta, h, t1)
    measured = 0.5 * (growth[1.0] - growth[-1.0]) / window / (6.0 * depth * ls * ls)
    g = _g_factor(q0[:, :3])
    inside = (t >= t1) & (t <= t2)
    if np.ptp(g) < 1e-9:
        predicted = gain_pendulum(omega, float(g.mean())) * action_factor(omega, float(g.mean()))
    else:
        grid = np.linspace(g.min(), g.max(), 9)
        local = np.interp(g, grid, [gain_pendulum(omega, x) * action_factor(omega, x)
                                    for x in grid])
        predicted = float(np.trapezoid(local[inside], t[inside]) / window)
    mean_g = float(np.trapezoid(g[inside], t[inside]) / window / G_L2)
    return PumpingMeasurement(omega=float(omega), measured=float(measured),
                              pendulum=float(predicted),
                              closed_form=gain_closed_form(omega, mean_g * G_L2),
                              mean_g_factor=mean_g, window_tau=window)


def orbit_g_factor(orbit: str = "genesis_south", n_samples: int = 1024) -> tuple[float, float,
                                                                                   float]:
    """(time mean, min, max) of (U_xx - U_yy)/12 along one period of a paper halo
    (:func:`halo.paper_orbit`): the factor on the pumping gain there."""
    ref = halo.ReferenceHalo(halo.paper_orbit(orbit), n_samples)
    g = _g_factor(ref.states[:-1, :3]) / G_L2  # uniform in time over one period
    return float(g.mean()), float(g.min()), float(g.max())
