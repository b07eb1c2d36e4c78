"""Static (nonrotating) formations at L2: equilibrium, closed forms, normal modes (Sec. III).

The equilibrium studied by the paper (Eqs. 19–21) has the parent on the x axis
at x_e, y_e = z_e = 0, and every tether along the x axis,
theta_i = (i - 1) pi, phi_i = pi/2: odd tethers point away from the Earth,
even ones toward it.  :func:`equilibrium` solves the *full* corrected
equations (Eqs. 12–13 from the Lagrangian) for x_e; the closed forms are

* Eq. (22) as printed (wrong for unequal masses or lengths),
* Eq. (22) corrected: from (19) with [1 + 2 C1] replaced by -[3 + 2 C1]
  (physics notes), expanded to first order in x_e:
  x_e = sum mu_i (l_i^2 - s_i l_i) / (1 - 2 sum mu_i s_i l_i + 4 sum mu_i l_i^2),
  s_i = (-1)^(i-1);
* Eq. (23), the symmetric N = 2 case (right as printed).

:func:`normal_modes` linearises the full equations about the equilibrium (the
Jacobian of the first-order system in x, y, z, theta_i, phi_i and their rates,
by fourth-order central differences of :func:`eom.accelerations`) and returns
all its oscillation frequencies and real eigenvalues, not only the two rigid
tether modes sqrt(12) n and sqrt(13) n the paper quotes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from . import eom


def _validate(lengths, mass_ratios):
    mu = eom.validate_mass_ratios(mass_ratios)
    l = np.atleast_1d(np.asarray(lengths, dtype=np.float64))
    if l.shape != mu.shape:
        raise ValueError(f"lengths must have length N = {mu.size}, got shape {l.shape}")
    if not np.all(np.isfinite(l)) or np.any(l <= 0):
        raise ValueError(f"lengths must be finite and > 0 (units eps*ell), got {l}")
    return l, mu


def _signs(n_sub: int) -> np.ndarray:
    return np.array([(-1.0) ** i for i in range(n_sub)])  # (-1)^(i-1), i = 1..N


def equilibrium_q(x_e: float, n_sub: int) -> np.ndarray:
    """q = [x_e, 0, 0, theta_i = (i-1) pi, phi_i = pi/2] (Eqs. 20–21)."""
    th = np.array([np.pi * (i % 2) for i in range(n_sub)])
    return np.concatenate([[x_e, 0.0, 0.0], th, np.full(n_sub, np.pi / 2)])


def _zero(n_sub):
    return np.zeros(n_sub)


def equilibrium(lengths, mass_ratios, equations: str = "corrected") -> float:
    """x_e (S_L units) of the collinear static formation from the full equations.

    Args:
        lengths: tether lengths l_i (units eps*ell), length N.
        mass_ratios: mu_i = m_i/m, length N.
        equations: "corrected" (default) or "paper" (the printed Eq. 12, whose
            own root differs from both closed forms for unequal tethers).
    """
    l, mu = _validate(lengths, mass_ratios)
    n_sub = mu.size
    z = _zero(n_sub)

    def xdd(x):
        q = equilibrium_q(x, n_sub)
        return eom.accelerations(q, np.zeros_like(q), l, z, z, mu, equations=equations)[0]

    guess = x_e_closed_form(l, mu, "corrected")
    width = max(10.0 * abs(guess), 10.0 * float(np.max(l)) ** 2, 1e-12)
    a, b = guess - width, guess + width
    for _ in range(60):
        if xdd(a) * xdd(b) < 0:
            break
        width *= 2.0
        a, b = guess - width, guess + width
    else:  # pragma: no cover - the x equation is monotone near L2
        raise RuntimeError("equilibrium: could not bracket x_e")
    return brentq(xdd, a, b, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)


def equilibrium_tensions(lengths, mass_ratios) -> np.ndarray:
    """Tensions T_i/(m_i n^2 eps ell) at the equilibrium (positive: taut)."""
    l, mu = _validate(lengths, mass_ratios)
    q = equilibrium_q(equilibrium(l, mu), mu.size)
    z = _zero(mu.size)
    return eom.tensions(q, np.zeros_like(q), l, z, z, mu)


def x_e_closed_form(lengths, mass_ratios, form: str = "corrected") -> float:
    """x_e from a closed form: "corrected" Eq. (22), "printed" Eq. (22), "symmetric" Eq. (23)."""
    l, mu = _validate(lengths, mass_ratios)
    s = _signs(mu.size)
    a = np.sum(mu * s * l)
    b = np.sum(mu * l**2)
    if form == "corrected":
        return float((b - a) / (1.0 - 2.0 * a + 4.0 * b))
    if form == "printed":
        return float(np.sum(mu * (7 * s * l + 9 * l**2)) / (9.0 + 18.0 * (a + 2.0 * b)))
    if form == "symmetric":
        if mu.size != 2:
            raise ValueError(f"form 'symmetric' (Eq. 23) is for N = 2, got N = {mu.size}")
        return float(b / (1.0 + 4.0 * b))
    raise ValueError(f"form must be 'corrected', 'printed' or 'symmetric', got {form!r}")


def jacobian(lengths, mass_ratios, x_e: float | None = None,
             equations: str = "corrected") -> np.ndarray:
    """Jacobian of (q, q') -> (q', q'') of the full equations at the equilibrium.

    Fourth-order central differences of :func:`eom.accelerations`; the step of
    the parent coordinates is scaled by the shortest tether (the tether rows
    depend on parent displacements through displacement / l).
    """
    l, mu = _validate(lengths, mass_ratios)
    n_sub = mu.size
    if x_e is None:
        x_e = equilibrium(l, mu, equations)
    z = _zero(n_sub)
    q0 = equilibrium_q(x_e, n_sub)
    nq = q0.size
    state0 = np.concatenate([q0, np.zeros(nq)])
    steps = np.concatenate([np.full(3, 1e-4 * min(1.0, l.min())), np.full(2 * n_sub, 1e-4)])
    steps = np.concatenate([steps, steps])

    def f(state):
        qdd = eom.accelerations(state[:nq], state[nq:], l, z, z, mu, equations=equations)
        return np.concatenate([state[nq:], qdd])

    jac = np.empty((2 * nq, 2 * nq))
    for k in range(2 * nq):
        e = np.zeros(2 * nq)
        e[k] = steps[k]
        jac[:, k] = (-f(state0 + 2 * e) + 8 * f(state0 + e) - 8 * f(state0 - e)
                     + f(state0 - 2 * e)) / (12 * steps[k])
    return jac


class NormalModes(NamedTuple):
    """Linearised dynamics about the static equilibrium.

    frequencies: oscillation frequencies (units of n), ascending, one per
    conjugate pair of imaginary eigenvalues; real_eigenvalues: the real
    eigenvalues (a saddle gives a +-lambda pair; the positive one is unstable).
    """

    frequencies: np.ndarray
    real_eigenvalues: np.ndarray


def normal_modes(lengths, mass_ratios, x_e: float | None = None,
                 equations: str = "corrected") -> NormalModes:
    """All normal-mode frequencies (units of n) and real eigenvalues at the equilibrium.

    ``equations="paper"`` linearises the printed equations instead (about their
    own equilibrium), which shifts the modes in which the parent recoils.
    """
    eig = np.linalg.eigvals(jacobian(lengths, mass_ratios, x_e, equations))
    scale = np.max(np.abs(eig))
    is_real = np.abs(eig.imag) < 1e-6 * scale
    is_osc = (eig.imag > 1e-6 * scale) & (np.abs(eig.real) < 1e-6 * scale)
    freqs = np.sort(eig.imag[is_osc])
    reals = np.sort(eig.real[is_real & (np.abs(eig.real) > 1e-6 * scale)])
    return NormalModes(freqs, reals)


def rigid_tether_frequencies_paper(x_e: float = 0.0):
    """The paper's estimates after Eq. (25): sqrt(3 + 3 C1) and sqrt(4 + 3 C1), C1 = 3/(1+x_e)^3."""
    c1 = eom.K_GRAV / (1.0 + x_e) ** 3
    return np.sqrt(3.0 + 3.0 * c1), np.sqrt(4.0 + 3.0 * c1)
