"""Station-keeping of the formation's centre of mass on its reference: a periodic LQR.

The centre of mass obeys Hill's equations to O(l^2), so it is linearised about the periodic
reference (:class:`~tether_gym.physics.halo.ReferenceHalo`, or the L2 point):

- :func:`interval_matrices`: over each control interval k of one period, the
  state-transition matrix Phi_k and the response Gamma_k to a constant acceleration held over
  the interval (a zero-order hold), from the variational equations along the reference;
- :func:`periodic_lqr_gains`: the periodic Riccati recursion over them, iterated over
  periods until it converges, gives the phase-indexed gains K_k of u = -K_k dx; at the L2
  point the discrete algebraic Riccati equation.

The classical controller (``tether_gym.agents.classical``) flies these gains itself; the
env flies them with ``actuators.thrust_command: hold`` (``tether_gym.envs.core``).  A
reference is named by a key: ``("point", x_e)`` for the L2 point, ``("halo", name,
period)`` for a halo, ``name`` being a paper orbit or ``"family:<family>@<A_z km>"``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.linalg
from scipy.integrate import solve_ivp

from tether_gym.physics import halo

__all__ = ["interval_matrices", "periodic_lqr_gains", "reference_of"]


@functools.lru_cache(maxsize=16)
def interval_matrices(reference_key: tuple, interval_tau: float
                      ) -> tuple[np.ndarray, np.ndarray, float]:
    """Zero-order-hold discretisation of Hill's equations along the reference.

    Returns (Phi (M, 6, 6), Gamma (M, 6, 3), bin_tau): over bin k of the period (M bins of
    bin_tau ~ ``interval_tau``), Phi_k is the state-transition matrix and Gamma_k the
    response to a unit acceleration held over the bin, from the variational equations
    integrated along the reference (DOP853, rtol 1e-11).  At the L2 point: one bin, from the
    matrix exponential, and bin_tau = inf.
    """
    b = np.zeros((6, 3))
    b[3:, :] = np.eye(3)
    if reference_key[0] == "point":
        a = halo.hill_jacobian(np.array([reference_key[1], 0, 0, 0, 0, 0]))
        aug = np.zeros((9, 9))
        aug[:6, :6] = a
        aug[:6, 6:] = b
        e = scipy.linalg.expm(aug * interval_tau)
        return e[None, :6, :6], e[None, :6, 6:], math.inf
    _, orbit_name, period = reference_key
    ref = reference_of(orbit_name)
    m = max(1, int(round(period / interval_tau)))
    h = period / m
    phis = np.empty((m, 6, 6))
    gams = np.empty((m, 6, 3))

    def rhs(t, s):
        x = s[:6]
        jac = halo.hill_jacobian(x)
        out = np.empty(60)
        out[:6] = halo.hill_rhs(t, x)
        out[6:42] = (jac @ s[6:42].reshape(6, 6)).ravel()
        out[42:] = (jac @ s[42:].reshape(6, 3) + b).ravel()
        return out

    for k in range(m):
        s0 = np.concatenate([ref.state_at_phase(k / m), np.eye(6).ravel(), np.zeros(18)])
        sol = solve_ivp(rhs, (0.0, h), s0, method="DOP853", rtol=1e-11, atol=1e-13)
        phis[k] = sol.y[6:42, -1].reshape(6, 6)
        gams[k] = sol.y[42:, -1].reshape(6, 3)
    return phis, gams, h


@functools.lru_cache(maxsize=16)
def periodic_lqr_gains(reference_key: tuple, interval_tau: float, q_pos: float, q_vel: float,
                       r_acc: float, n_periods: int = 6) -> tuple[np.ndarray, float]:
    """Phase-indexed LQR gains (M, 3, 6) of the centre of mass about the reference.

    The periodic Riccati recursion over :func:`interval_matrices`, iterated backward over
    ``n_periods`` periods (it converges in two or three); at the L2 point the discrete
    algebraic Riccati equation.  Weights diag(q_pos x3, q_vel x3) and r_acc I (nondimensional
    units).  Returns (gains, bin_tau).
    """
    phis, gams, h = interval_matrices(reference_key, interval_tau)
    q = np.diag([q_pos] * 3 + [q_vel] * 3)
    r = np.eye(3) * r_acc
    if math.isinf(h):
        p = scipy.linalg.solve_discrete_are(phis[0], gams[0], q, r)
        k = np.linalg.solve(r + gams[0].T @ p @ gams[0], gams[0].T @ p @ phis[0])
        return k[None], h
    m = phis.shape[0]
    p = q.copy()
    gains = np.zeros((m, 3, 6))
    for _ in range(n_periods):
        for k in range(m - 1, -1, -1):
            phi, gam = phis[k], gams[k]
            kk = np.linalg.solve(r + gam.T @ p @ gam, gam.T @ p @ phi)
            gains[k] = kk
            p = q + phi.T @ p @ (phi - gam @ kk)
            p = 0.5 * (p + p.T)
    return gains, h


def reference_of(orbit_name: str) -> halo.ReferenceHalo:
    """The reference halo a key names (a paper orbit or ``family:<family>@<A_z km>``)."""
    kind, _, rest = orbit_name.partition(":")
    if kind == "family":
        family, az = rest.split("@")
        return halo.reference_halo(halo.halo_orbit(float(az), family))
    return halo.reference_halo(orbit_name)
