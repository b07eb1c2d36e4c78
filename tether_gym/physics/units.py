"""Scales of the Sun–Earth Hill problem and SI <-> nondimensional conversions.

Everything inside :mod:`tether_gym.physics` is nondimensional, in the units of
the seed paper (Eqs. 10–11):

====================  =====================================  ==================
quantity              unit                                   value
====================  =====================================  ==================
time ``tau``          ``1/n``                                58.13 days
length (S_L, tether)  ``eps * ell``                          1,496,555 km
velocity              ``eps * ell * n``                      297.96 m/s
acceleration          ``eps * ell * n**2``                   5.93e-5 m/s^2
force on the parent   ``m * n**2 * eps * ell`` (m: total)    Eq. 12 right side
tension of tether i   ``m_i * n**2 * eps * ell``             Eq. 13c right side
====================  =====================================  ==================

``ell = (mu_E / n**2)**(1/3)`` is Hill's length scale and ``eps = (1/3)**(1/3)``
the distance of L2 from the Earth in units of ``ell``.  Rates of angles are in
units of ``n`` (a spin of "30 n" is ``theta' = 30``).
"""

from __future__ import annotations

import math

#: Mean motion of the Sun–Earth rotating frame [rad/s] (paper, after Eq. 5).
N_RAD_S: float = 1.99099e-7
#: Gravitational parameter of the Earth [m^3/s^2].
MU_EARTH_M3_S2: float = 3.986004418e14
#: Hill's length scale ell = (mu_E / n^2)^(1/3) [m] (Eq. 10).
ELL_M: float = (MU_EARTH_M3_S2 / N_RAD_S**2) ** (1.0 / 3.0)
#: Distance of L2 from the Earth in units of ell (Sec. III.A).
EPS: float = (1.0 / 3.0) ** (1.0 / 3.0)
#: Length unit of S_L coordinates and tether lengths, eps * ell [m] (Eq. 11).
LENGTH_UNIT_M: float = EPS * ELL_M
#: Velocity unit eps * ell * n [m/s].
VELOCITY_UNIT_M_S: float = LENGTH_UNIT_M * N_RAD_S
#: Acceleration unit eps * ell * n^2 [m/s^2].
ACCELERATION_UNIT_M_S2: float = LENGTH_UNIT_M * N_RAD_S**2
#: Seconds in a day.
SECONDS_PER_DAY: float = 86400.0
#: Nondimensional time tau per day.
TAU_PER_DAY: float = N_RAD_S * SECONDS_PER_DAY


def m_to_nd(length_m):
    """Length [m] -> S_L units (eps * ell)."""
    return length_m / LENGTH_UNIT_M


def nd_to_m(length_nd):
    """S_L units (eps * ell) -> length [m]."""
    return length_nd * LENGTH_UNIT_M


def km_to_nd(length_km):
    """Length [km] -> S_L units (eps * ell)."""
    return length_km * 1e3 / LENGTH_UNIT_M


def nd_to_km(length_nd):
    """S_L units (eps * ell) -> length [km]."""
    return length_nd * LENGTH_UNIT_M / 1e3


def s_to_tau(time_s):
    """Time [s] -> tau = n t."""
    return time_s * N_RAD_S


def tau_to_s(tau):
    """tau = n t -> time [s]."""
    return tau / N_RAD_S


def days_to_tau(time_days):
    """Time [days] -> tau = n t."""
    return time_days * TAU_PER_DAY


def tau_to_days(tau):
    """tau = n t -> time [days]."""
    return tau / TAU_PER_DAY


def m_s_to_nd(speed_m_s):
    """Speed [m/s] -> units of eps * ell * n."""
    return speed_m_s / VELOCITY_UNIT_M_S


def nd_to_m_s(speed_nd):
    """Speed in units of eps * ell * n -> [m/s]."""
    return speed_nd * VELOCITY_UNIT_M_S


def m_s2_to_nd(accel_m_s2):
    """Acceleration [m/s^2] -> units of eps * ell * n^2."""
    return accel_m_s2 / ACCELERATION_UNIT_M_S2


def nd_to_m_s2(accel_nd):
    """Acceleration in units of eps * ell * n^2 -> [m/s^2]."""
    return accel_nd * ACCELERATION_UNIT_M_S2


def force_newton_to_nd(force_newton, mass_kg):
    """Force [N] on a body, scaled by a mass [kg], -> units of mass * eps * ell * n^2.

    For the parent thrust of Eq. 12 pass the *total* formation mass; for the
    tension of tether i (Eq. 13c) pass the subsatellite mass m_i.
    """
    return force_newton / (mass_kg * ACCELERATION_UNIT_M_S2)


def force_nd_to_newton(force_nd, mass_kg):
    """Inverse of :func:`force_newton_to_nd`: nondimensional force -> [N]."""
    return force_nd * mass_kg * ACCELERATION_UNIT_M_S2


def rate_nmean_to_rad_s(rate_n):
    """Angular rate in units of n -> [rad/s]."""
    return rate_n * N_RAD_S


def rad_s_to_rate_nmean(rate_rad_s):
    """Angular rate [rad/s] -> units of n."""
    return rate_rad_s / N_RAD_S


def linear_law_duration_tau(l0, l1, rate):
    """Duration of the linear law (Eq. 26) from l0 to l1 at dl/dtau = rate (consistent units)."""
    return (l1 - l0) / rate


def exponential_law_duration_tau(l0, l1, rate):
    """Duration of the exponential law (Eq. 27) from l0 to l1 with exponent rate (1/tau)."""
    return math.log(l1 / l0) / rate
