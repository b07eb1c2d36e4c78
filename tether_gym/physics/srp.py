"""Solar radiation pressure (SRP) on the formation: a cannonball model per body.

Each body b (the parent, each subsatellite) of cross-section A_b [m^2], reflectivity
coefficient C_r,b (1: absorbs everything, 2: a flat mirror facing the Sun) and mass m_b feels

    a_b = C_r,b A_b P / m_b   along +x (away from the Sun),

P the solar radiation pressure: the solar constant over c at the Sun-Earth L2 distance,
1361 W/m^2 / c / 1.01^2 = 4.45e-6 N/m^2 (:data:`PRESSURE_L2_N_M2`).  In Hill's problem the
Sun is at infinity along -x, so the direction and the magnitude are the same everywhere in the
rotating frame (the halo's ~1e6 km excursions change P by < 1.5 %, which Hill's approximation
drops with the Sun's other distance terms).  No eclipse: the Earth's shadow does not reach L2's
halos.

A uniform field in the rotating frame is conservative: per unit total mass its potential is
-sum_b mu_b a_b x_b, and the Jacobi energy minus that stays constant at constant length
(:func:`potential`, ``tests/physics/test_srp.py``).

The equations of motion take it as external forces (:func:`rhs_forces`): on the parent's
coordinate R the total, sum_b mu_b a_b (per unit total mass), and on each subsatellite's
relative coordinate r_i its own a_i (per unit subsatellite mass).  Two closed forms follow from
the static equilibrium of a collinear formation along x at L2 (gravity gradient U_xx = 9):

- equal accelerations a for every body move the whole formation by dx = -a/9 (its tensions do
  not change): :func:`equilibrium_shift`;
- different ones change each tension by m_i (a_i - a_bar) . u_i, a_bar = sum_b mu_b a_b the
  mass-weighted mean: :func:`tension_change`.  A subsatellite with more area per mass than the
  formation's mean, on the anti-sunward side (u_i = +x), is pulled outward: its tension rises;
  on the sunward side it falls.
"""

from __future__ import annotations

import numpy as np

from . import units

#: Solar constant [W/m^2] (IAU 2015 nominal, 1361 W/m^2) over the speed of light, at 1 AU.
PRESSURE_1AU_N_M2 = 1361.0 / 299_792_458.0
#: At the Sun-Earth L2 distance, 1.01 AU.
PRESSURE_L2_N_M2 = PRESSURE_1AU_N_M2 / 1.01**2
#: U_xx at L2 in Hill's units (3 + 2 K / R^3 with K = 3, R = 1).
U_XX_L2 = 9.0


def accelerations_m_s2(area_m2, mass_kg, reflectivity, pressure_n_m2=PRESSURE_L2_N_M2):
    """a_b = C_r A P / m [m/s^2], per body (arrays broadcast)."""
    area = np.asarray(area_m2, dtype=np.float64)
    mass = np.asarray(mass_kg, dtype=np.float64)
    cr = np.asarray(reflectivity, dtype=np.float64)
    if np.any(mass <= 0.0) or np.any(area < 0.0) or np.any(cr < 0.0):
        raise ValueError("SRP needs masses > 0, areas >= 0 and reflectivities >= 0")
    return cr * area * float(pressure_n_m2) / mass


def rhs_forces(a_parent_nd: float, a_sub_nd, mass_ratios) -> tuple[np.ndarray, np.ndarray]:
    """(parent_force (3,), sub_force (N, 3)) for :func:`eom.formation_rhs` and the propagators,
    from the bodies' SRP accelerations along +x (nondimensional, eps*ell*n^2)."""
    mu = np.asarray(mass_ratios, dtype=np.float64)
    a_sub = np.broadcast_to(np.asarray(a_sub_nd, dtype=np.float64), mu.shape)
    fp = np.zeros(3)
    fp[0] = (1.0 - mu.sum()) * a_parent_nd + float(np.dot(mu, a_sub))
    fsub = np.zeros((mu.size, 3))
    fsub[:, 0] = a_sub
    return fp, fsub


def differential_forces(a_parent_nd: float, a_sub_nd, mass_ratios
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Like :func:`rhs_forces` without the formation's mean acceleration a_bar: no force on the
    centre of mass, each subsatellite's tether coordinate gets a_i - a_bar.  The relative
    dynamics are exactly those under the full SRP (the mean is a uniform field, which only
    moves the centre of mass); the centre of mass then flies the SRP-free orbit, as it would
    fly an SRP-displaced halo designed for a_bar, to Hill's approximation."""
    mu = np.asarray(mass_ratios, dtype=np.float64)
    a_sub = np.broadcast_to(np.asarray(a_sub_nd, dtype=np.float64), mu.shape)
    abar = mean_acceleration(a_parent_nd, a_sub, mu)
    fsub = np.zeros((mu.size, 3))
    fsub[:, 0] = a_sub - abar
    return np.zeros(3), fsub


def mean_acceleration(a_parent_nd: float, a_sub_nd, mass_ratios) -> float:
    """a_bar = mu_P a_P + sum_i mu_i a_i, the formation's mean SRP acceleration."""
    return float(rhs_forces(a_parent_nd, a_sub_nd, mass_ratios)[0][0])


def equilibrium_shift(a_nd: float) -> float:
    """dx of the static equilibrium at L2 under a uniform acceleration a along +x, to first
    order: U_xx dx + a = 0 (toward the Earth for a > 0)."""
    return -float(a_nd) / U_XX_L2


def tension_change(a_parent_nd: float, a_sub_nd, mass_ratios, u) -> np.ndarray:
    """Change of each static tension T_i/(m_i n^2 eps ell): (a_i - a_bar) x . u_i (u (N, 3))."""
    mu = np.asarray(mass_ratios, dtype=np.float64)
    a_sub = np.broadcast_to(np.asarray(a_sub_nd, dtype=np.float64), mu.shape)
    abar = mean_acceleration(a_parent_nd, a_sub, mu)
    return (a_sub - abar) * np.asarray(u, dtype=np.float64)[:, 0]


def potential(y, l, a_parent_nd: float, a_sub_nd, mass_ratios) -> np.ndarray:
    """-sum_b mu_b a_b x_b per unit total mass for internal state(s) y (..., 6+6N), l (..., N):
    the uniform field's potential, to add to :func:`invariants.jacobi_energy`."""
    mu = np.asarray(mass_ratios, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n = mu.size
    x_parent = y[..., 0]
    u_x = y[..., 6:].reshape(y.shape[:-1] + (n, 6))[..., 0]
    x_sub = x_parent[..., None] + np.asarray(l, dtype=np.float64) * u_x
    a_sub = np.broadcast_to(np.asarray(a_sub_nd, dtype=np.float64), mu.shape)
    return -((1.0 - mu.sum()) * a_parent_nd * x_parent + np.sum(mu * a_sub * x_sub, axis=-1))


def to_nd(a_m_s2):
    """m/s^2 -> eps*ell*n^2."""
    return np.asarray(a_m_s2, dtype=np.float64) / units.ACCELERATION_UNIT_M_S2


def tension_to_carry_m_s2(spin_nmean: float, length_m: float) -> float:
    """The centripetal acceleration l (theta' + 1)^2 n^2 [m/s^2] of a tether spinning at
    ``spin_nmean``: a differential SRP acceleration above about this slackens it."""
    return float(length_m) * (float(spin_nmean) + 1.0) ** 2 * units.N_RAD_S**2


def spin_to_carry(delta_a_m_s2: float, length_m: float) -> float:
    """The spin theta' [n] at which the centripetal acceleration equals a differential SRP
    acceleration ``delta_a_m_s2`` on an ``length_m`` tether."""
    return float(np.sqrt(abs(delta_a_m_s2) / float(length_m)) / units.N_RAD_S - 1.0)
