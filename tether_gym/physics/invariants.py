"""Jacobi-like integral of the formation and the power that changes it.

For constant lengths and no forces the Lagrangian of Eqs. (4)–(8) does not
depend on time, so the Jacobi-like integral

    h = sum_k mu_k [ |v_k|^2 / 2 - (3 X_k^2 - Z_k^2) / 2 ]
        - (1/eps^3) [ mu_P / |R| + sum_i mu_i U_i(R, l_i u_i) ]

is conserved (k runs over the parent and the subsatellites, v_k is the
rotating-frame velocity, X_k, Z_k the S_E coordinates in eps*ell units,
U_i the expansion of Eq. 8).  With variable lengths, thrust or tether forces
it changes at the rate of the power of the non-potential forces:

    dh/dtau = - sum_i mu_i T_i l_i'          (reels; T_i per unit m_i)
              + F_P . v_P                      (thrust per unit total mass)
              + sum_i mu_i f_i . r_i'          (forces on the tether coordinates)

All quantities per unit total mass, in units of (eps*ell*n)^2.
"""

from __future__ import annotations

import numpy as np

from . import eom


def _split(y, n_sub):
    y = np.asarray(y, dtype=np.float64)
    tether = y[..., 6:].reshape(y.shape[:-1] + (n_sub, 6))
    return y[..., :3], y[..., 3:6], tether[..., :3], tether[..., 3:]


def jacobi_energy(y, l, ld, mass_ratios) -> np.ndarray:
    """Jacobi-like energy h of the internal state(s) y (..., 6+6N).

    l, ld: tether lengths and rates, (..., N).  For constant lengths (ld = 0)
    this is the conserved integral; otherwise the physical Jacobi energy whose
    rate is :func:`power`.
    """
    mu = eom.validate_mass_ratios(mass_ratios)
    n_sub = mu.size
    pos, vel, u, ud = _split(y, n_sub)
    l = np.asarray(l, dtype=np.float64)[..., None]
    ld = np.asarray(ld, dtype=np.float64)[..., None]
    big_r = pos + np.array([1.0, 0.0, 0.0])
    r_norm = np.linalg.norm(big_r, axis=-1)

    def body(p, v):
        return 0.5 * np.sum(v * v, axis=-1) - 0.5 * (3.0 * p[..., 0] ** 2 - p[..., 2] ** 2)

    mu_p = 1.0 - mu.sum()
    h = mu_p * (body(big_r, vel) - eom.K_GRAV / r_norm)
    r = l * u
    rd = ld * u + l * ud
    p_sub = big_r[..., None, :] + r
    v_sub = vel[..., None, :] + rd
    rho_u = np.sum(big_r[..., None, :] * u, axis=-1) / r_norm[..., None]
    rn = r_norm[..., None]
    lv = l[..., 0]
    # Eq. (8)
    big_u = (1.0 / rn) * (1.0 - rho_u * lv / rn + 0.5 * (3.0 * rho_u**2 - 1.0) * lv**2 / rn**2)
    h = h + np.sum(mu * (body(p_sub, v_sub) - eom.K_GRAV * big_u), axis=-1)
    return h


def power(y, l, ld, tension, mass_ratios, parent_force=None) -> np.ndarray:
    """dh/dtau: power of the reels (tension times reel rate) and of the thrust.

    y (..., 6+6N); l, ld, tension (..., N) with tension T_i/(m_i n^2 eps ell);
    parent_force (..., 3) per unit total mass (default none).
    """
    mu = eom.validate_mass_ratios(mass_ratios)
    _, vel, _, _ = _split(y, mu.size)
    p = -np.sum(mu * np.asarray(tension) * np.asarray(ld), axis=-1)
    if parent_force is not None:
        p = p + np.sum(np.asarray(parent_force) * vel, axis=-1)
    return p


def tether_angular_momentum(y, l, ld, mass_ratios) -> np.ndarray:
    """z-component of the subsatellites' angular momentum about the parent, inertial.

    sum_i mu_i l_i^2 sin^2(phi_i) (theta_i' + 1), per unit total mass: the
    quantity behind the 1/l^2 spin-up estimate of retrieval.
    """
    mu = eom.validate_mass_ratios(mass_ratios)
    _, _, u, ud = _split(y, mu.size)
    l = np.asarray(l)[..., None]
    ld = np.asarray(ld)[..., None]
    r = l * u
    rd = ld * u + l * ud
    hz = r[..., 0] * rd[..., 1] - r[..., 1] * rd[..., 0] + (r[..., 0] ** 2 + r[..., 1] ** 2)
    return np.sum(mu * hz, axis=-1)
