"""Halo orbits about L2 in Hill's restricted three-body problem (paper Sec. IV.A, Table 1).

Model
-----
A single spacecraft in the Sun–Earth Hill problem, paper Eq. (12) with no tethers, in the
nondimensional units of :mod:`tether_gym.physics.units`: lengths in ``eps * ell``
(1,496,555 km, which is also the Earth–L2 distance), time ``tau = n t`` (58.13 days), velocities
in ``eps * ell * n`` (297.96 m/s).  The origin is L2, ``x`` points from the Earth away from the Sun,
``z`` is normal to the ecliptic::

    x'' - 2 y' - (3 - 1/r^3)(1 + x) = 0
    y'' + 2 x'  + y / r^3           = 0
    z'' + (1 + 1/r^3) z             = 0,     r = eps * |R|,  R = (1 + x, y, z)

so ``1/r^3 = 3/|R|^3``.  The state layout used everywhere in this module is

=====  ======  ===========================  ==================
index  symbol  meaning                      unit
=====  ======  ===========================  ==================
0      x       position, S_L frame          eps * ell
1      y       position, S_L frame          eps * ell
2      z       position, S_L frame          eps * ell
3      x'      velocity d x / d tau         eps * ell * n
4      y'      velocity d y / d tau         eps * ell * n
5      z'      velocity d z / d tau         eps * ell * n
=====  ======  ===========================  ==================

Written as Richardson's Lindstedt–Poincaré form ``x'' - 2y' - (1 + 2 c2) x = d/dx sum_{n>=3}
c_n rho^n P_n(x/rho)`` (and the y, z analogues), the Hill problem at L2 has ``gamma = 1`` (the
length unit *is* the L2 distance), ``c2 = 4`` and ``c_n = 3 (-1)^n`` for ``n >= 3``, because
``3/|R| = 3 sum_n (-1)^n rho^n P_n(x/rho)`` and the tidal terms are exactly quadratic
(checked numerically in the tests).  Linearised at L2 the in-plane eigenvalues are
``s^2 = 1 +- sqrt(28)`` (saddle ``+-2.5083``, centre frequency ``2.0716``) and the vertical
frequency is ``2``.

Halo orbits
-----------
Halo orbits are symmetric about the x–z plane: if ``s(t)`` is a solution then so is
``G s(-t)`` with ``G = diag(1, -1, 1, -1, 1, -1)``.  An orbit that crosses ``y = 0``
perpendicularly (``x' = z' = 0``) twice is periodic.  Following the paper (Table 1:
``y(0) = x'(0) = z'(0) = 0``), the differential corrector :func:`correct_halo` **holds z(0)
fixed** and corrects ``x(0)`` and ``y'(0)`` until the half-period crossing of ``y = 0`` has
``x' = z' = 0``.  This convention reproduces every row of Table 1 (see :data:`PAPER_HALOS`).

Families follow the paper: an orbit started at the Earth-side crossing (``x(0) < 0``) is
*northern* if ``z(0) > 0`` and *southern* if ``z(0) < 0``; the two are mirror images in z.
(Beware: part of the CR3BP literature names the classes the other way round, after the sign of
the largest z excursion, which is at the far crossing ``t = T/2`` and has the opposite sign of
``z(0)`` for every orbit of this module.)

The orbits are violently unstable (largest monodromy eigenvalue of order 1e3 per period), so a
corrected initial condition propagated in double precision leaves the orbit after a few periods.
:class:`ReferenceHalo` therefore builds the periodic reference trajectory from one half period
and the x–z symmetry, so that it is periodic by construction.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import minimize_scalar

from tether_gym.physics import units

__all__ = [
    "AZ_KM_RANGE",
    "GENESIS_NORTH",
    "GENESIS_SOUTH",
    "PAPER_HALOS",
    "SYMMETRY",
    "TABLE1",
    "HaloConvergenceError",
    "HaloOrbit",
    "PrintedHalo",
    "UnstableMode",
    "ReferenceHalo",
    "RichardsonCoefficients",
    "RichardsonGuess",
    "continue_family",
    "correct_halo",
    "halo_orbit",
    "hill_energy",
    "hill_jacobian",
    "hill_rhs",
    "hill_variational_rhs",
    "l2_linear_eigenvalues",
    "l2_unstable_mode",
    "paper_orbit",
    "reference_halo",
    "richardson_coefficients",
    "richardson_guess",
]

#: Reflection about the x–z plane combined with time reversal: ``G s(-t)`` is a solution.
SYMMETRY: np.ndarray = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
SYMMETRY.setflags(write=False)

_FAMILIES = ("northern", "southern")
#: Allowed Richardson amplitude parameter of :func:`halo_orbit` [km].  The family's z0 peaks at
#: ~0.50208 (751,400 km, x0 ~ -0.662); Richardson's z0 passes that at A_z ~ 886,000 km, beyond
#: which no z0-fixed halo exists, so the range stops short of it.
AZ_KM_RANGE: tuple[float, float] = (100e3, 850e3)
# Earth radius in eps * ell units is ~4.3e-3; stop an escaping trajectory well before it.
_COLLISION_RADIUS = 1e-2


# --------------------------------------------------------------------------------------------
# Equations of motion
# --------------------------------------------------------------------------------------------
def hill_rhs(t: float, s: np.ndarray) -> np.ndarray:
    """Right-hand side of Hill's equations (paper Eq. 12, no tethers) at L2.

    Args:
        t: [tau] time, unused (the system is autonomous); kept for ``solve_ivp``.
        s: state ``(x, y, z, x', y', z')`` in eps*ell and eps*ell*n (module table).

    Returns:
        ``(x', y', z', x'', y'', z'')`` in eps*ell*n and eps*ell*n^2.
    """
    x, y, z, vx, vy, vz = s[0], s[1], s[2], s[3], s[4], s[5]
    big_x = 1.0 + x
    r2 = big_x * big_x + y * y + z * z
    inv_r3 = 3.0 / (r2 * math.sqrt(r2))  # 1/r^3 of Eq. (12), r = eps |R|
    return np.array(
        [
            vx,
            vy,
            vz,
            2.0 * vy + (3.0 - inv_r3) * big_x,
            -2.0 * vx - inv_r3 * y,
            -(1.0 + inv_r3) * z,
        ]
    )


def hill_jacobian(s: np.ndarray) -> np.ndarray:
    """Jacobian ``d f / d s`` (6x6) of :func:`hill_rhs`, analytic.

    Args:
        s: state ``(x, y, z, x', y', z')`` (only the position enters).

    Returns:
        ``[[0, I], [U_rr, C]]`` with the gravity-gradient block ``U_rr`` and the Coriolis block
        ``C = [[0, 2, 0], [-2, 0, 0], [0, 0, 0]]``; nondimensional (units of n and n^2).
    """
    pos = np.array([1.0 + s[0], s[1], s[2]])
    r2 = float(pos @ pos)
    r = math.sqrt(r2)
    # Gradient of -3 R/|R|^3 plus the tidal/centrifugal diag(3, 0, -1).
    grad = -3.0 / (r2 * r) * np.eye(3) + 9.0 / (r2 * r2 * r) * np.outer(pos, pos)
    grad[0, 0] += 3.0
    grad[2, 2] -= 1.0
    jac = np.zeros((6, 6))
    jac[0:3, 3:6] = np.eye(3)
    jac[3:6, 0:3] = grad
    jac[3, 4] = 2.0
    jac[4, 3] = -2.0
    return jac


def hill_variational_rhs(t: float, s: np.ndarray) -> np.ndarray:
    """State plus state-transition matrix: ``s' = f(s)``, ``Phi' = (df/ds) Phi``.

    Args:
        t: [tau] time, unused.
        s: 42-vector, the state (6) followed by the row-major 6x6 STM ``Phi``.

    Returns:
        The 42-vector of derivatives.
    """
    phi = s[6:].reshape(6, 6)
    out = np.empty(42)
    out[:6] = hill_rhs(t, s)
    out[6:] = (hill_jacobian(s) @ phi).ravel()
    return out


def hill_energy(s: np.ndarray) -> np.ndarray:
    """Jacobi-like integral ``h = |v|^2/2 - (3/2)(1+x)^2 + z^2/2 - 3/|R|`` (conserved).

    This is the single-body case of ``h`` in the physics notes (units of (eps*ell*n)^2).

    Args:
        s: state(s) ``(..., 6)``.
    """
    s = np.asarray(s, dtype=float)
    big_x = 1.0 + s[..., 0]
    r = np.sqrt(big_x**2 + s[..., 1] ** 2 + s[..., 2] ** 2)
    v2 = np.sum(s[..., 3:6] ** 2, axis=-1)
    return 0.5 * v2 - 1.5 * big_x**2 + 0.5 * s[..., 2] ** 2 - 3.0 / r


def l2_linear_eigenvalues() -> np.ndarray:
    """Closed-form eigenvalues of the flow linearised at L2 [units of n].

    ``+-sqrt(1 + sqrt 28)`` (saddle), ``+-i sqrt(sqrt 28 - 1)`` (in-plane centre) and ``+-2i``
    (vertical), in that order.
    """
    saddle = math.sqrt(1.0 + math.sqrt(28.0))
    planar = math.sqrt(math.sqrt(28.0) - 1.0)
    return np.array([saddle, -saddle, 1j * planar, -1j * planar, 2j, -2j])


@dataclass(frozen=True)
class UnstableMode:
    """The coordinate of a reference's unstable mode: c = w(t) . (s - s_ref(t)).

    Linearised about the reference, c obeys c' = rate c + w(t)[3:] . a for an acceleration a
    on the spacecraft: it is the one direction of the deviation that grows on its own (x e
    per ``1/rate``), and what a station-keeping thrust has to hold near zero.  ``w`` is the
    left eigenvector of the monodromy matrix M for its largest eigenvalue lambda, carried
    along the orbit as w(t)^T = e^{rate t} w(0)^T Phi(t, 0)^{-1} with rate = ln(lambda)/T, so
    w(T) = w(0) (periodic).  At the L2 point it is the constant left eigenvector of the
    Jacobian for the saddle eigenvalue ``sqrt(1 + sqrt 28)``.  Scaled so that w(0)'s x
    component is 1: c is an x-equivalent deviation [eps*ell].

    Attributes:
        rate: [1/tau] growth rate of the mode.
        vectors: (K+1, 6) w at the reference's K+1 samples (uniform in phase, [0, T]); two
            equal rows at the L2 point.
        period: [tau] the reference's period (1.0 at the L2 point, where it is unused).
    """

    rate: float
    vectors: np.ndarray = field(repr=False)
    period: float

    def at_phase(self, phase) -> np.ndarray:
        """w (..., 6) at phase(s) in periods (linear between the samples, wrapped mod 1)."""
        k = self.vectors.shape[0] - 1
        x = np.mod(np.asarray(phase, dtype=float), 1.0) * k
        j = np.minimum(np.floor(x).astype(int), k - 1)
        f = (x - j)[..., None]
        return (1.0 - f) * self.vectors[j] + f * self.vectors[j + 1]


def l2_unstable_mode(x_e: float = 0.0) -> UnstableMode:
    """:class:`UnstableMode` of the collinear point at ``x = x_e`` [eps*ell] (L2: 0)."""
    jac = hill_jacobian(np.array([float(x_e), 0.0, 0.0, 0.0, 0.0, 0.0]))
    vals, vecs = np.linalg.eig(jac.T)  # left eigenvectors of the Jacobian
    j = int(np.argmax(vals.real))
    w = vecs[:, j].real / vecs[0, j].real
    return UnstableMode(float(vals[j].real), np.ascontiguousarray(np.vstack([w, w])), 1.0)


# --------------------------------------------------------------------------------------------
# Differential correction
# --------------------------------------------------------------------------------------------
class HaloConvergenceError(RuntimeError):
    """The differential corrector did not converge (the message says what was tried)."""


def _check_finite(name: str, value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number, got {value!r}") from exc
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def _check_positive(name: str, value) -> float:
    out = _check_finite(name, value)
    if out <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return out


def _collision_event(t, s):
    return (1.0 + s[0]) ** 2 + s[1] ** 2 + s[2] ** 2 - _COLLISION_RADIUS**2


_collision_event.terminal = True


def _crossing_event(direction: float):
    def event(t, s):
        return s[1]

    event.terminal = True
    event.direction = direction
    return event


def _initial_state(x0: float, z0: float, vy0: float) -> np.ndarray:
    return np.array([x0, 0.0, z0, 0.0, vy0, 0.0])


def _half_period_arc(x0, z0, vy0, rtol, atol, t_max, dense=False):
    """Integrate state + STM from ``(x0, 0, z0, 0, vy0, 0)`` to the next ``y = 0`` crossing.

    Returns ``(t_half, state_half, stm_half, sol)`` or ``None`` if no crossing was found.
    The event direction is opposite to the sign of ``vy0`` so that the start (``y = 0``) is
    never taken for the crossing.
    """
    s0 = np.concatenate([_initial_state(x0, z0, vy0), np.eye(6).ravel()])
    sol = solve_ivp(
        hill_variational_rhs,
        (0.0, t_max),
        s0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=[_crossing_event(-math.copysign(1.0, vy0)), _collision_event],
        dense_output=dense,
    )
    if len(sol.t_events[0]) == 0:
        return None
    t_half = float(sol.t_events[0][0])
    y_half = sol.y_events[0][0]
    return t_half, y_half[:6].copy(), y_half[6:].reshape(6, 6).copy(), sol


@dataclass(frozen=True)
class _Solution:
    x0: float
    z0: float
    vy0: float
    t_half: float
    state_half: np.ndarray
    stm_half: np.ndarray
    sol: object
    iterations: int
    residual: float


def _solve_symmetric(x0, z0, vy0, *, rtol, atol, tol, max_iter, max_step, t_max, dense):
    """Newton iteration on ``(x0, vy0)`` with ``z0`` fixed; see :func:`correct_halo`."""
    x_k, vy_k = x0, vy0
    history = []
    residual = math.inf
    for iteration in range(max_iter + 1):
        if vy_k == 0.0 or not (math.isfinite(x_k) and math.isfinite(vy_k)):
            break
        arc = _half_period_arc(x_k, z0, vy_k, rtol, atol, t_max, dense=dense)
        if arc is None:
            history.append((x_k, vy_k, "no y = 0 crossing"))
            break
        t_half, s_half, phi, sol = arc
        residual = max(abs(s_half[3]), abs(s_half[5]))
        history.append((x_k, vy_k, residual))
        if residual < tol:
            return _Solution(x_k, z0, vy_k, t_half, s_half, phi, sol, iteration, residual)
        if iteration == max_iter:
            break
        # Variation at the crossing, with the crossing time free: dy_f = 0 fixes dt.
        f_half = hill_rhs(0.0, s_half)
        vy_f = s_half[4]
        cols = (0, 4)  # d/dx0, d/dvy0
        jac = np.array(
            [[phi[row, c] - f_half[row] * phi[1, c] / vy_f for c in cols] for row in (3, 5)]
        )
        try:
            step = np.linalg.solve(jac, -np.array([s_half[3], s_half[5]]))
        except np.linalg.LinAlgError:
            history.append((x_k, vy_k, "singular 2x2 Jacobian"))
            break
        norm = float(np.hypot(*step))
        if norm > max_step:  # trust region: a far guess otherwise jumps off the family
            step *= max_step / norm
        x_k += float(step[0])
        vy_k += float(step[1])
    tried = "; ".join(
        f"x0={h[0]:.9g}, vy0={h[1]:.9g}: "
        + (h[2] if isinstance(h[2], str) else f"|(x', z')| at crossing = {h[2]:.3g}")
        for h in history[-4:]
    )
    raise HaloConvergenceError(
        f"halo differential correction (z0={z0!r} held fixed) did not converge from "
        f"x0={x0!r}, vy0={vy0!r} to tol={tol:g} in {max_iter} iterations "
        f"(rtol={rtol:g}, atol={atol:g}, max_step={max_step:g}); last iterates: {tried}"
    )


def _extremum(sol, index, t_lo, t_hi, n_grid=1025):
    """Max of |s_index(t)| of a dense solution on [t_lo, t_hi], refined by bounded search."""
    grid = np.linspace(t_lo, t_hi, n_grid)
    vals = np.abs(sol.sol(grid)[index])
    k = int(np.argmax(vals))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
    best = vals[k]
    if hi > lo:
        res = minimize_scalar(
            lambda t: -abs(sol.sol(t)[index]),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12},
        )
        best = max(best, -float(res.fun))
    return float(best)


def _range(sol, index, t_lo, t_hi, n_grid=1025):
    """(min, max) of s_index(t) of a dense solution on [t_lo, t_hi]."""
    grid = np.linspace(t_lo, t_hi, n_grid)
    vals = sol.sol(grid)[index]
    out = []
    for sign in (-1.0, 1.0):
        k = int(np.argmax(sign * vals))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
        res = minimize_scalar(
            lambda t, sgn=sign: -sgn * sol.sol(t)[index],
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12},
        )
        out.append(max(sign * vals[k], -float(res.fun)) * sign)
    return out[0], out[1]


def _sort_eigenvalues(eigs: np.ndarray) -> np.ndarray:
    order = np.lexsort((np.angle(eigs), -np.abs(eigs)))
    return eigs[order]


@dataclass(frozen=True, eq=False)
class HaloOrbit:
    """A corrected halo orbit, symmetric about the x–z plane.

    The initial state is ``(x0, 0, z0, 0, vy0, 0)`` (paper Table 1 convention), at the
    Earth-side crossing of the x–z plane for the usual ``vy0 > 0``.  Equality and hashing use
    ``(x0, z0, vy0, period)`` only.

    Attributes:
        x0: [eps*ell] x(0).
        z0: [eps*ell] z(0), held fixed by the corrector.
        vy0: [eps*ell*n] y'(0).
        period: [tau] full period (twice the half-period crossing time).
        monodromy: 6x6 state-transition matrix over one period (full-period integration).
        eigenvalues: the 6 monodromy eigenvalues, sorted by decreasing modulus (then angle).
        az_km: [km] true maximum |z| over the orbit.
        ay_km: [km] maximum |y| over the orbit.
        ax_km: [km] half the x extent, ``(x_max - x_min) / 2``.
        x_range_km: [km] ``(x_min, x_max)`` relative to L2.
        z_half: [eps*ell] z at the half-period crossing (the other extremum of z).
        x_half: [eps*ell] x at the half-period crossing.
        residual: [eps*ell*n] ``max(|x'|, |z'|)`` at the half-period crossing.
        iterations: Newton iterations used by the last correction.
        label: where the orbit came from (paper row name, Richardson amplitude, ...).
    """

    x0: float
    z0: float
    vy0: float
    period: float
    monodromy: np.ndarray = field(repr=False)
    eigenvalues: np.ndarray = field(repr=False)
    az_km: float = math.nan
    ay_km: float = math.nan
    ax_km: float = math.nan
    x_range_km: tuple[float, float] = (math.nan, math.nan)
    z_half: float = math.nan
    x_half: float = math.nan
    residual: float = math.nan
    iterations: int = 0
    label: str = ""

    def _key(self) -> tuple[float, float, float, float]:
        return (self.x0, self.z0, self.vy0, self.period)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, HaloOrbit):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @property
    def period_days(self) -> float:
        """[days] full period."""
        return float(units.tau_to_days(self.period))

    @property
    def half_period(self) -> float:
        """[tau] time of the second crossing of y = 0."""
        return 0.5 * self.period

    @property
    def family(self) -> str:
        """``"northern"`` if ``z0 > 0`` else ``"southern"`` (paper Sec. IV.A convention)."""
        return "northern" if self.z0 > 0.0 else "southern"

    @property
    def initial_state(self) -> np.ndarray:
        """``(x0, 0, z0, 0, vy0, 0)`` in eps*ell and eps*ell*n."""
        return _initial_state(self.x0, self.z0, self.vy0)

    @property
    def largest_eigenvalue(self) -> float:
        """Modulus of the unstable monodromy eigenvalue (growth factor per period)."""
        return float(np.abs(self.eigenvalues[0]))

    @property
    def stability_index(self) -> float:
        """``(lambda_max + 1/lambda_max) / 2``."""
        lam = self.largest_eigenvalue
        return 0.5 * (lam + 1.0 / lam)

    @property
    def jacobi_energy(self) -> float:
        """Jacobi-like integral ``h`` of :func:`hill_energy` on this orbit."""
        return float(hill_energy(self.initial_state))

    def mirrored(self) -> HaloOrbit:
        """The other family's orbit (z -> -z): same x0, vy0, period; monodromy ``D M D``."""
        flip = np.diag([1.0, 1.0, -1.0, 1.0, 1.0, -1.0])
        mono = flip @ self.monodromy @ flip
        mono.setflags(write=False)
        return HaloOrbit(
            x0=self.x0,
            z0=-self.z0,
            vy0=self.vy0,
            period=self.period,
            monodromy=mono,
            eigenvalues=self.eigenvalues,
            az_km=self.az_km,
            ay_km=self.ay_km,
            ax_km=self.ax_km,
            x_range_km=self.x_range_km,
            z_half=-self.z_half,
            x_half=self.x_half,
            residual=self.residual,
            iterations=self.iterations,
            label=f"mirror of {self.label}" if self.label else "mirror",
        )


def _build_orbit(solution: _Solution, *, rtol, atol, label) -> HaloOrbit:
    t_half = solution.t_half
    sol = solution.sol
    # Monodromy from a full-period STM integration of the corrected state.
    s0 = np.concatenate([_initial_state(solution.x0, solution.z0, solution.vy0), np.eye(6).ravel()])
    full = solve_ivp(
        hill_variational_rhs, (0.0, 2.0 * t_half), s0, method="DOP853", rtol=rtol, atol=atol
    )
    mono = full.y[6:, -1].reshape(6, 6).copy()
    mono.setflags(write=False)
    eigs = _sort_eigenvalues(np.linalg.eigvals(mono))
    eigs.setflags(write=False)
    # Extents: the second half is the mirror image y -> -y, so the half arc suffices.
    az = _extremum(sol, 2, 0.0, t_half)
    ay = _extremum(sol, 1, 0.0, t_half)
    x_min, x_max = _range(sol, 0, 0.0, t_half)
    return HaloOrbit(
        x0=solution.x0,
        z0=solution.z0,
        vy0=solution.vy0,
        period=2.0 * t_half,
        monodromy=mono,
        eigenvalues=eigs,
        az_km=float(units.nd_to_km(az)),
        ay_km=float(units.nd_to_km(ay)),
        ax_km=float(units.nd_to_km(0.5 * (x_max - x_min))),
        x_range_km=(float(units.nd_to_km(x_min)), float(units.nd_to_km(x_max))),
        z_half=float(solution.state_half[2]),
        x_half=float(solution.state_half[0]),
        residual=solution.residual,
        iterations=solution.iterations,
        label=label,
    )


def correct_halo(
    x0: float,
    z0: float,
    vy0: float,
    *,
    rtol: float = 1e-13,
    atol: float = 1e-15,
    tol: float = 1e-12,
    max_iter: int = 50,
    max_step: float = 0.02,
    t_max: float = 6.0,
    label: str = "",
) -> HaloOrbit:
    """Differentially correct a symmetric halo orbit, holding ``z(0)`` fixed.

    Starting from ``(x0, 0, z0, 0, vy0, 0)`` the state and STM are integrated (DOP853) to the
    next ``y = 0`` crossing at ``t_half``; Newton's method on ``(x0, vy0)`` drives
    ``(x', z')(t_half)`` to zero, with the crossing-time variation
    ``dt = -(Phi_y,x0 dx0 + Phi_y,vy0 dvy0) / y'(t_half)`` eliminated, i.e. the 2x2 matrix
    ``Phi_[x',z'],[x0,vy0] - f_[x',z'] Phi_y,[x0,vy0] / y'``.  Steps longer than ``max_step``
    are shortened (trust region).  The period is ``2 t_half``.

    Args:
        x0: [eps*ell] initial guess of x(0).
        z0: [eps*ell] z(0), held fixed.
        vy0: [eps*ell*n] initial guess of y'(0); nonzero.
        rtol, atol: integrator tolerances.
        tol: [eps*ell*n] convergence threshold on ``max(|x'|, |z'|)`` at the crossing.
        max_iter: maximum number of Newton steps.
        max_step: longest Newton step in the (x0, vy0) plane.
        t_max: [tau] give up looking for the crossing after this time.
        label: free text stored in the result.

    Returns:
        The corrected :class:`HaloOrbit` (with monodromy and true extents).

    Raises:
        ValueError: a non-finite argument (named in the message), ``vy0 == 0``, bad options.
        HaloConvergenceError: (a RuntimeError) Newton did not converge; the message lists the
            starting point, the options and the last iterates.
    """
    x0 = _check_finite("x0", x0)
    z0 = _check_finite("z0", z0)
    vy0 = _check_finite("vy0", vy0)
    if vy0 == 0.0:
        raise ValueError("vy0 must be nonzero (the orbit must cross the x-z plane)")
    rtol = _check_positive("rtol", rtol)
    atol = _check_positive("atol", atol)
    tol = _check_positive("tol", tol)
    max_step = _check_positive("max_step", max_step)
    t_max = _check_positive("t_max", t_max)
    if int(max_iter) != max_iter or max_iter < 1:
        raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")
    solution = _solve_symmetric(
        x0,
        z0,
        vy0,
        rtol=rtol,
        atol=atol,
        tol=tol,
        max_iter=int(max_iter),
        max_step=max_step,
        t_max=t_max,
        dense=True,
    )
    return _build_orbit(solution, rtol=rtol, atol=atol, label=label)


# --------------------------------------------------------------------------------------------
# Paper orbits (Table 1 and the Genesis/SOHO orbit of Sec. IV.A)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PrintedHalo:
    """A halo initial condition as printed in the paper (nondimensional, Table 1 convention).

    Attributes:
        name: key for :func:`paper_orbit`.
        az_km_nominal: [km] the paper's A_z label (nominal; not the orbit's true max |z|).
        period_days: [days] printed period T.
        x0: [eps*ell] printed x(0).
        z0: [eps*ell] printed z(0).
        vy0: [eps*ell*n] printed y'(0).
    """

    name: str
    az_km_nominal: float | None
    period_days: float
    x0: float
    z0: float
    vy0: float


#: Table 1 of the paper, in print order.
TABLE1: tuple[PrintedHalo, ...] = (
    PrintedHalo("table1_200000", 200_000.0, 179.019, -0.177286, 0.118246, 1.019281),
    PrintedHalo("table1_400000", 400_000.0, 178.659, -0.222130, 0.229499, 1.165691),
    PrintedHalo("table1_600000", 600_000.0, 177.964, -0.292768, 0.328974, 1.383916),
)
#: Genesis/SOHO-like orbit of Sec. IV.A, northern (z0 > 0).  The printed period 178.85 days is
#: 0.0086 day short of the corrected 178.8586 (it looks truncated, not rounded).
GENESIS_NORTH = PrintedHalo("genesis_north", None, 178.85, -0.198127, 0.179589, 1.088221)
#: Genesis/SOHO-like orbit of Sec. IV.A, southern (z0 < 0).
GENESIS_SOUTH = PrintedHalo("genesis_south", None, 178.85, -0.198127, -0.179589, 1.088221)
#: All printed orbits by name.
PAPER_HALOS: dict[str, PrintedHalo] = {p.name: p for p in (*TABLE1, GENESIS_NORTH, GENESIS_SOUTH)}


@functools.lru_cache(maxsize=16)
def paper_orbit(name: str) -> HaloOrbit:
    """Correct a printed paper orbit (holding its printed z0) and return it (cached).

    Args:
        name: one of ``"table1_200000"``, ``"table1_400000"``, ``"table1_600000"``,
            ``"genesis_north"``, ``"genesis_south"`` (keys of :data:`PAPER_HALOS`).
    """
    if name not in PAPER_HALOS:
        raise ValueError(f"name must be one of {sorted(PAPER_HALOS)}, got {name!r}")
    printed = PAPER_HALOS[name]
    return correct_halo(printed.x0, printed.z0, printed.vy0, label=f"paper {name}")


# --------------------------------------------------------------------------------------------
# Richardson (1980) third-order initial guess
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RichardsonCoefficients:
    """Coefficients of Richardson's third-order halo solution for the Hill problem at L2.

    With ``gamma = 1``, ``c2 = 4``, ``c3 = -3``, ``c4 = 3``.  ``lam`` is the in-plane frequency
    [n], ``k`` the y/x amplitude ratio, ``delta = lam^2 - c2`` the frequency mismatch; the
    others as in Richardson (1980), Celestial Mechanics 22, 241–253.
    """

    c2: float
    c3: float
    c4: float
    lam: float
    k: float
    delta: float
    a21: float
    a22: float
    a23: float
    a24: float
    a31: float
    a32: float
    b21: float
    b22: float
    b31: float
    b32: float
    d21: float
    d31: float
    d32: float
    s1: float
    s2: float
    l1: float
    l2: float


@functools.lru_cache(maxsize=1)
def richardson_coefficients() -> RichardsonCoefficients:
    """Richardson's coefficients for Hill's L2 (``c2 = 4``, ``c_n = 3 (-1)^n``).

    Formulas as in Richardson (1980) and Koon, Lo, Marsden & Ross (2011), checked against two
    independent public implementations.
    """
    c2, c3, c4 = 4.0, -3.0, 3.0
    lam = math.sqrt(0.5 * (2.0 - c2 + math.sqrt(9.0 * c2 * c2 - 8.0 * c2)))
    k = (lam**2 + 1.0 + 2.0 * c2) / (2.0 * lam)  # = 2 lam / (lam^2 + 1 - c2)
    delta = lam**2 - c2
    d1 = 3.0 * lam**2 / k * (k * (6.0 * lam**2 - 1.0) - 2.0 * lam)
    d2 = 8.0 * lam**2 / k * (k * (11.0 * lam**2 - 1.0) - 2.0 * lam)
    a21 = 3.0 * c3 * (k**2 - 2.0) / (4.0 * (1.0 + 2.0 * c2))
    a22 = 3.0 * c3 / (4.0 * (1.0 + 2.0 * c2))
    a23 = -3.0 * c3 * lam / (4.0 * k * d1) * (3.0 * k**3 * lam - 6.0 * k * (k - lam) + 4.0)
    a24 = -3.0 * c3 * lam / (4.0 * k * d1) * (2.0 + 3.0 * k * lam)
    b21 = -3.0 * c3 * lam / (2.0 * d1) * (3.0 * k * lam - 4.0)
    b22 = 3.0 * c3 * lam / d1
    d21 = -c3 / (2.0 * lam**2)
    a31 = -9.0 * lam / (4.0 * d2) * (4.0 * c3 * (k * a23 - b21) + k * c4 * (4.0 + k**2)) + (
        9.0 * lam**2 + 1.0 - c2
    ) / (2.0 * d2) * (3.0 * c3 * (2.0 * a23 - k * b21) + c4 * (2.0 + 3.0 * k**2))
    a32 = (
        -1.0
        / d2
        * (
            9.0 * lam / 4.0 * (4.0 * c3 * (k * a24 - b22) + k * c4)
            + 1.5 * (9.0 * lam**2 + 1.0 - c2) * (c3 * (k * b22 + d21 - 2.0 * a24) - c4)
        )
    )
    b31 = (
        3.0
        / (8.0 * d2)
        * (
            8.0 * lam * (3.0 * c3 * (k * b21 - 2.0 * a23) - c4 * (2.0 + 3.0 * k**2))
            + (9.0 * lam**2 + 1.0 + 2.0 * c2) * (4.0 * c3 * (k * a23 - b21) + k * c4 * (4.0 + k**2))
        )
    )
    b32 = (
        1.0
        / d2
        * (
            9.0 * lam * (c3 * (k * b22 + d21 - 2.0 * a24) - c4)
            + 3.0 / 8.0 * (9.0 * lam**2 + 1.0 + 2.0 * c2) * (4.0 * c3 * (k * a24 - b22) + k * c4)
        )
    )
    d31 = 3.0 / (64.0 * lam**2) * (4.0 * c3 * a24 + c4)
    d32 = 3.0 / (64.0 * lam**2) * (4.0 * c3 * (a23 - d21) + c4 * (4.0 + k**2))
    den = 2.0 * lam * (lam * (1.0 + k**2) - 2.0 * k)
    s1 = (
        1.5 * c3 * (2.0 * a21 * (k**2 - 2.0) - a23 * (k**2 + 2.0) - 2.0 * k * b21)
        - 3.0 / 8.0 * c4 * (3.0 * k**4 - 8.0 * k**2 + 8.0)
    ) / den
    s2 = (
        1.5 * c3 * (2.0 * a22 * (k**2 - 2.0) + a24 * (k**2 + 2.0) + 2.0 * k * b22 + 5.0 * d21)
        + 3.0 / 8.0 * c4 * (12.0 - k**2)
    ) / den
    l1 = -1.5 * c3 * (2.0 * a21 + a23 + 5.0 * d21) - 3.0 / 8.0 * c4 * (12.0 - k**2)
    l1 += 2.0 * lam**2 * s1
    l2 = 1.5 * c3 * (a24 - 2.0 * a22) + 9.0 / 8.0 * c4 + 2.0 * lam**2 * s2
    return RichardsonCoefficients(
        c2=c2,
        c3=c3,
        c4=c4,
        lam=lam,
        k=k,
        delta=delta,
        a21=a21,
        a22=a22,
        a23=a23,
        a24=a24,
        a31=a31,
        a32=a32,
        b21=b21,
        b22=b22,
        b31=b31,
        b32=b32,
        d21=d21,
        d31=d31,
        d32=d32,
        s1=s1,
        s2=s2,
        l1=l1,
        l2=l2,
    )


def _check_family(family) -> str:
    if family not in _FAMILIES:
        raise ValueError(f"family must be 'northern' or 'southern', got {family!r}")
    return family


@dataclass(frozen=True)
class RichardsonGuess:
    """Richardson's third-order halo of vertical amplitude parameter ``A_z``.

    Attributes:
        az_km: [km] Richardson's amplitude parameter A_z (coefficient of cos tau_1 in z).
        ax_km: [km] A_x from the amplitude constraint ``l1 Ax^2 + l2 Az^2 + delta = 0``.
        family: ``"northern"`` (``delta_m = +1``, z(0) > 0) or ``"southern"`` (``-1``).
        x0, z0: [eps*ell] state at ``tau_1 = 0`` (the Earth-side x–z plane crossing).
        vy0: [eps*ell*n] y'(0).
        period: [tau] third-order period ``2 pi / (lam * nu)``, ``nu = 1 + s1 Ax^2 + s2 Az^2``.
    """

    az_km: float
    ax_km: float
    family: str
    x0: float
    z0: float
    vy0: float
    period: float

    @property
    def period_days(self) -> float:
        """[days] third-order period."""
        return float(units.tau_to_days(self.period))

    def state_at(self, tau) -> np.ndarray:
        """Third-order state ``(..., 6)`` at time(s) tau [tau] (``tau_1 = lam nu tau``)."""
        rc = richardson_coefficients()
        ax, az = units.km_to_nd(self.ax_km), units.km_to_nd(self.az_km)
        dm = 1.0 if self.family == "northern" else -1.0
        nu = 1.0 + rc.s1 * ax**2 + rc.s2 * az**2
        rate = rc.lam * nu
        t1 = rate * np.asarray(tau, dtype=float)
        ax2, az2 = ax * ax, az * az
        cx2, cx3 = rc.a23 * ax2 - rc.a24 * az2, rc.a31 * ax**3 - rc.a32 * ax * az2
        cy2, cy3 = rc.b21 * ax2 - rc.b22 * az2, rc.b31 * ax**3 - rc.b32 * ax * az2
        cz3 = rc.d32 * az * ax2 - rc.d31 * az**3
        x = rc.a21 * ax2 + rc.a22 * az2 - ax * np.cos(t1) + cx2 * np.cos(2 * t1)
        x = x + cx3 * np.cos(3 * t1)
        y = rc.k * ax * np.sin(t1) + cy2 * np.sin(2 * t1) + cy3 * np.sin(3 * t1)
        z = dm * (
            az * np.cos(t1) + rc.d21 * ax * az * (np.cos(2 * t1) - 3.0) + cz3 * np.cos(3 * t1)
        )
        vx = rate * (ax * np.sin(t1) - 2 * cx2 * np.sin(2 * t1) - 3 * cx3 * np.sin(3 * t1))
        vy = rate * (rc.k * ax * np.cos(t1) + 2 * cy2 * np.cos(2 * t1) + 3 * cy3 * np.cos(3 * t1))
        vz = (
            dm
            * rate
            * (-az * np.sin(t1) - 2 * rc.d21 * ax * az * np.sin(2 * t1) - 3 * cz3 * np.sin(3 * t1))
        )
        return np.stack(np.broadcast_arrays(x, y, z, vx, vy, vz), axis=-1)


def richardson_guess(az_km: float, family: str = "northern") -> RichardsonGuess:
    """Richardson's (1980) third-order analytic halo for Hill's L2, as an initial guess.

    Uses ``gamma = 1`` and ``c_n`` of the Hill problem (module docstring); the phase is
    ``tau_1 = 0`` (x minimum, y = 0), so the guess is in the corrector's convention.

    Args:
        az_km: [km] Richardson's vertical amplitude parameter A_z, in (0, 1e6].  It is the
            coefficient of ``cos tau_1`` in z, not the orbit's true max |z|.
        family: ``"northern"`` (z0 > 0) or ``"southern"`` (z0 < 0).
    """
    az_km = _check_finite("az_km", az_km)
    if not 0.0 < az_km <= 1e6:
        raise ValueError(f"az_km must be in (0, 1e6] km, got {az_km!r}")
    family = _check_family(family)
    rc = richardson_coefficients()
    az = units.km_to_nd(az_km)
    ax = math.sqrt(-(rc.l2 * az * az + rc.delta) / rc.l1)
    nu = 1.0 + rc.s1 * ax**2 + rc.s2 * az**2
    guess = RichardsonGuess(
        az_km=az_km,
        ax_km=float(units.nd_to_km(ax)),
        family=family,
        x0=math.nan,
        z0=math.nan,
        vy0=math.nan,
        period=2.0 * math.pi / (rc.lam * nu),
    )
    s0 = guess.state_at(0.0)
    return RichardsonGuess(
        az_km=guess.az_km,
        ax_km=guess.ax_km,
        family=family,
        x0=float(s0[0]),
        z0=float(s0[2]),
        vy0=float(s0[4]),
        period=guess.period,
    )


# --------------------------------------------------------------------------------------------
# Continuation and the A_z-parametrised family
# --------------------------------------------------------------------------------------------
_CONTINUATION_OPTIONS = dict(
    rtol=1e-13, atol=1e-15, tol=1e-12, max_iter=25, max_step=0.02, t_max=6.0
)


def _march(x0, z0_start, vy0, z0_targets, *, dz_max, min_dz, dense_last):
    """Natural-parameter continuation in z0 with a secant predictor and step halving.

    ``(x0, z0_start, vy0)`` must be a converged orbit.  Yields a converged ``_Solution`` at
    each value of ``z0_targets`` in order.
    """
    prev = None  # (z0, x0, vy0) of the solution before the current one
    cur = (z0_start, x0, vy0)
    for target in z0_targets:
        dz_try = dz_max
        while True:
            remaining = target - cur[0]
            if abs(remaining) <= dz_try:
                z_new, reached = target, True
            else:
                z_new, reached = cur[0] + math.copysign(dz_try, remaining), False
            dz = z_new - cur[0]
            if prev is None:
                guess = (cur[1], cur[2])
            else:  # secant predictor through the last two solutions
                frac = dz / (cur[0] - prev[0])
                guess = (cur[1] + frac * (cur[1] - prev[1]), cur[2] + frac * (cur[2] - prev[2]))
            try:
                solution = _solve_symmetric(
                    guess[0],
                    z_new,
                    guess[1],
                    dense=dense_last and reached,
                    **_CONTINUATION_OPTIONS,
                )
            except HaloConvergenceError:
                if dz_try / 2.0 < min_dz:
                    raise
                dz_try /= 2.0
                continue
            if dz != 0.0:
                prev = cur
            cur = (z_new, solution.x0, solution.vy0)
            if reached:
                yield solution
                break
            dz_try = min(dz_max, 2.0 * dz_try)


def continue_family(
    orbit: HaloOrbit,
    z0_values: Sequence[float],
    *,
    dz_max: float = 0.02,
) -> list[HaloOrbit]:
    """Natural-parameter continuation of a halo family in ``z0``.

    Each orbit is corrected with ``z0`` held fixed, from a secant (linear) extrapolation of the
    previous two solutions (the previous solution alone for the first step).  Steps longer than
    ``dz_max`` are split, and a failed step is halved (down to 1e-6).

    Args:
        orbit: a converged orbit to start from.
        z0_values: [eps*ell] the z0 values wanted, visited in the given order.
        dz_max: [eps*ell] largest continuation step.

    Returns:
        One :class:`HaloOrbit` per entry of ``z0_values`` (with monodromy and extents).
    """
    if not isinstance(orbit, HaloOrbit):
        raise ValueError(f"orbit must be a HaloOrbit, got {type(orbit).__name__}")
    targets = [_check_finite("z0_values", z) for z in z0_values]
    dz_max = _check_positive("dz_max", dz_max)
    out = []
    for solution in _march(
        orbit.x0, orbit.z0, orbit.vy0, targets, dz_max=dz_max, min_dz=1e-6, dense_last=True
    ):
        out.append(
            _build_orbit(
                solution,
                rtol=_CONTINUATION_OPTIONS["rtol"],
                atol=_CONTINUATION_OPTIONS["atol"],
                label=f"continued from {orbit.label or 'orbit'}",
            )
        )
    return out


#: Richardson amplitude [km] whose guess converges directly for sure; seeds the continuation.
_SEED_AZ_KM = 300e3


def _plausible(solution: _Solution, guess: RichardsonGuess) -> bool:
    """The corrected orbit is the halo the guess meant (not another symmetric family)."""
    period = 2.0 * solution.t_half
    return abs(period - guess.period) < 0.05 * guess.period and solution.vy0 > 0.0


@functools.lru_cache(maxsize=256)
def _halo_orbit_cached(az_km: float, family: str) -> HaloOrbit:
    guess = richardson_guess(az_km, family)
    label = f"richardson A_z={az_km:.6g} km {family}"
    opts = dict(_CONTINUATION_OPTIONS, max_iter=80)
    try:
        solution = _solve_symmetric(guess.x0, guess.z0, guess.vy0, dense=True, **opts)
        if _plausible(solution, guess):
            return _build_orbit(solution, rtol=opts["rtol"], atol=opts["atol"], label=label)
    except HaloConvergenceError:
        pass
    # Fallback: continue in z0 from a converged smaller Richardson orbit to this z0.
    seed_guess = richardson_guess(min(_SEED_AZ_KM, az_km), family)
    seed = _solve_symmetric(seed_guess.x0, seed_guess.z0, seed_guess.vy0, dense=False, **opts)
    (solution,) = _march(
        seed.x0, seed.z0, seed.vy0, [guess.z0], dz_max=0.02, min_dz=1e-6, dense_last=True
    )
    return _build_orbit(
        solution, rtol=opts["rtol"], atol=opts["atol"], label=label + " (z0 continuation)"
    )


def halo_orbit(az_km: float, family: str = "northern") -> HaloOrbit:
    """Halo orbit of Richardson amplitude ``az_km``, without any tabulated input (cached).

    The Richardson third-order guess (:func:`richardson_guess`) gives ``z0``, held fixed, and
    the first ``(x0, vy0)``; :func:`correct_halo`'s damped Newton corrects them.  If that fails
    (or lands on an orbit whose period is more than 5 % from Richardson's), the orbit is
    instead reached by z0 continuation from the corrected Richardson orbit of
    A_z = 300,000 km.  Verified for A_z from 100,000 to 850,000 km in both families (the direct
    damped Newton converged everywhere on a 10,000 km grid; the continuation is a safety net).
    Above ~886,000 km Richardson's z0 exceeds the family's largest z0 (~0.50208, a fold of the
    family in z0), so no z0-fixed halo exists there.

    Args:
        az_km: [km] Richardson's amplitude parameter A_z in ``AZ_KM_RANGE`` = [1e5, 8.5e5] (the
            true max |z| is recorded in ``HaloOrbit.az_km`` and differs from it).
        family: ``"northern"`` (z0 > 0) or ``"southern"`` (z0 < 0).
    """
    az_km = _check_finite("az_km", az_km)
    if not AZ_KM_RANGE[0] <= az_km <= AZ_KM_RANGE[1]:
        raise ValueError(
            f"az_km must be in [{AZ_KM_RANGE[0]:g}, {AZ_KM_RANGE[1]:g}] km, got {az_km!r}"
        )
    family = _check_family(family)
    return _halo_orbit_cached(az_km, family)


# --------------------------------------------------------------------------------------------
# Periodic, phase-indexed reference trajectory
# --------------------------------------------------------------------------------------------
class ReferenceHalo:
    """Periodic reference trajectory of one corrected halo orbit, indexed by phase.

    Construction (periodic by construction): the first half period ``[0, T/2]`` is integrated
    forward from the corrected state (DOP853, ``rtol`` 1e-13) and sampled on a uniform grid of
    ``n_samples/2 + 1`` points; the second half follows from the x–z symmetry
    ``s(T - t) = G s(t)``, ``G = diag(1, -1, 1, -1, 1, -1)``.  So ``s(T) = s(0)`` exactly and
    the unstable mode, which a straight full-period propagation would amplify ~1e3-fold, never
    enters.  Between samples, positions are a cubic Hermite spline using the velocities and
    velocities a cubic Hermite spline using the accelerations (both C1 and periodic).  With the
    default 4096 samples the interpolant matches a direct integration of the first half period
    to ~1e-13 in position and velocity even midway between samples (1024 samples: ~1e-11,
    256: ~1e-8); over the second half it differs from a straight full-period propagation by
    ~1e-12, which is that propagation's own error growth.  Tested to be below 1e-9.

    Args:
        orbit: a corrected :class:`HaloOrbit`.
        n_samples: number of samples per period (even, >= 64).
        rtol, atol: tolerances of the half-period integration.
    """

    def __init__(
        self, orbit: HaloOrbit, n_samples: int = 4096, *, rtol: float = 1e-13, atol: float = 1e-15
    ) -> None:
        if not isinstance(orbit, HaloOrbit):
            raise ValueError(f"orbit must be a HaloOrbit, got {type(orbit).__name__}")
        if int(n_samples) != n_samples or n_samples < 64 or n_samples % 2:
            raise ValueError(f"n_samples must be an even integer >= 64, got {n_samples!r}")
        n_samples = int(n_samples)
        self.orbit = orbit
        self.period = float(orbit.period)
        self.n_samples = n_samples
        half = n_samples // 2
        t_half = 0.5 * self.period
        times_half = np.linspace(0.0, t_half, half + 1)
        sol = solve_ivp(
            hill_rhs,
            (0.0, t_half),
            orbit.initial_state,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            t_eval=times_half,
        )
        first = sol.y.T  # (half + 1, 6)
        second = first[half - 1 :: -1] * SYMMETRY  # s(T - t_k) = G s(t_k), k = half-1 .. 0
        states = np.concatenate([first, second], axis=0)  # n_samples + 1 rows, t in [0, T]
        times = np.linspace(0.0, self.period, n_samples + 1)
        accel = np.array([hill_rhs(0.0, s)[3:] for s in states])
        self.times = times
        self.states = states
        self.states.setflags(write=False)
        #: (n_samples + 1, 3) accelerations at the samples (the velocity spline's slopes).
        self.accelerations = accel
        self.accelerations.setflags(write=False)
        self._pos = CubicHermiteSpline(times, states[:, :3], states[:, 3:], axis=0)
        self._vel = CubicHermiteSpline(times, states[:, 3:], accel, axis=0)

    @functools.cached_property
    def unstable_mode(self) -> UnstableMode:
        """:class:`UnstableMode` of this orbit at the samples (one full-period STM integration,
        DOP853, rtol 1e-12, sampled at :attr:`times`)."""
        s0 = np.concatenate([self.orbit.initial_state, np.eye(6).ravel()])
        sol = solve_ivp(hill_variational_rhs, (0.0, self.period), s0, method="DOP853",
                        rtol=1e-12, atol=1e-14, t_eval=self.times)
        phis = sol.y[6:].T.reshape(-1, 6, 6)
        vals, vecs = np.linalg.eig(phis[-1].T)
        j = int(np.argmax(np.abs(vals)))
        w0 = vecs[:, j].real / vecs[0, j].real
        rate = math.log(abs(vals[j].real)) / self.period
        w = np.linalg.solve(np.transpose(phis, (0, 2, 1)), np.broadcast_to(w0, (len(phis), 6))
                            [..., None])[..., 0] * np.exp(rate * self.times)[:, None]
        w[-1] = w0  # periodic: the integration reproduces it to ~1e-9
        w.setflags(write=False)
        return UnstableMode(rate, w, self.period)

    def state_at_phase(self, phase) -> np.ndarray:
        """State ``(..., 6)`` at phase(s) in units of periods (wrapped mod 1; 0 = initial state)."""
        phase = np.asarray(phase, dtype=float)
        t = np.mod(phase, 1.0) * self.period
        return np.concatenate([self._pos(t), self._vel(t)], axis=-1)

    def state_at_time(self, tau, t0: float = 0.0) -> np.ndarray:
        """State ``(..., 6)`` at time(s) tau [tau] if the orbit was at phase 0 at ``t0`` [tau]."""
        return self.state_at_phase((np.asarray(tau, dtype=float) - t0) / self.period)

    def phase_at_time(self, tau, t0: float = 0.0):
        """Phase in [0, 1) at time(s) tau [tau] for phase 0 at ``t0``."""
        return np.mod((np.asarray(tau, dtype=float) - t0) / self.period, 1.0)

    def deviation(self, state, tau, t0: float = 0.0) -> np.ndarray:
        """``state - reference`` ``(..., 6)``, the reference taken at the same time phase.

        The deviation is measured at phase ``(tau - t0)/T mod 1``, i.e. against where the
        reference spacecraft is *at that time*, not against the nearest point of the orbit
        (use :meth:`closest_phase` for that).  Units: eps*ell and eps*ell*n (convert with
        :mod:`tether_gym.physics.units`).

        Args:
            state: parent state(s) ``(..., 6)``.
            tau: [tau] time(s) of the state(s).
            t0: [tau] time at which the reference was at phase 0.
        """
        state = np.asarray(state, dtype=float)
        return state - self.state_at_time(tau, t0)

    def position_deviation_km(self, state, tau, t0: float = 0.0):
        """[km] norm of the position part of :meth:`deviation`."""
        dev = self.deviation(state, tau, t0)
        return units.nd_to_km(np.linalg.norm(dev[..., :3], axis=-1))

    def closest_phase(self, position):
        """Phase in [0, 1) of the orbit point nearest to ``position`` (..., 3) [eps*ell].

        Minimises the distance over the samples, then refines with a bounded scalar search on
        the spline within one sample spacing either side.
        """
        pos = np.asarray(position, dtype=float)
        if pos.shape[-1] != 3:
            raise ValueError(f"position must have shape (..., 3), got {pos.shape}")
        flat = pos.reshape(-1, 3)
        samples = self.states[:-1, :3]
        dt = self.period / self.n_samples
        out = np.empty(len(flat))
        for i, p in enumerate(flat):
            k = int(np.argmin(np.sum((samples - p) ** 2, axis=1)))
            t_k = self.times[k]
            res = minimize_scalar(
                lambda t, p=p: float(np.sum((self._pos(np.mod(t, self.period)) - p) ** 2)),
                bounds=(t_k - dt, t_k + dt),
                method="bounded",
                options={"xatol": 1e-13},
            )
            t_best = res.x if res.fun <= np.sum((samples[k] - p) ** 2) else t_k
            out[i] = np.mod(t_best / self.period, 1.0)
        out = out.reshape(pos.shape[:-1])
        return float(out) if out.ndim == 0 else out


@functools.lru_cache(maxsize=64)
def _reference_cached(orbit: HaloOrbit, n_samples: int) -> ReferenceHalo:
    return ReferenceHalo(orbit, n_samples)


def reference_halo(name_or_orbit: str | HaloOrbit, n_samples: int = 4096) -> ReferenceHalo:
    """Cached :class:`ReferenceHalo` of a paper orbit name (see :func:`paper_orbit`) or orbit."""
    orbit = paper_orbit(name_or_orbit) if isinstance(name_or_orbit, str) else name_or_orbit
    if not isinstance(orbit, HaloOrbit):
        raise ValueError(
            f"name_or_orbit must be a paper orbit name or a HaloOrbit, "
            f"got {type(name_or_orbit).__name__}"
        )
    return _reference_cached(orbit, int(n_samples))


@njit(cache=True)
def hermite_reference_state(states, accelerations, period, tau, out):
    """Compiled twin of :meth:`ReferenceHalo.state_at_time` (``t0 = 0``) for step loops.

    ``states`` (K+1, 6) and ``accelerations`` (K+1, 3) are a :class:`ReferenceHalo`'s samples
    on a uniform grid over one ``period`` [tau]; the state at ``tau`` (wrapped mod the period)
    is written to ``out`` (6,) with the same cubic Hermite splines (positions with the
    velocities as slopes, velocities with the accelerations).
    """
    k = states.shape[0] - 1
    h = period / k
    t = tau - period * math.floor(tau / period)
    j = int(t / h)
    if j > k - 1:
        j = k - 1
    if j < 0:
        j = 0
    s = (t - j * h) / h
    s2 = s * s
    s3 = s2 * s
    h00 = 2.0 * s3 - 3.0 * s2 + 1.0
    h10 = (s3 - 2.0 * s2 + s) * h
    h01 = -2.0 * s3 + 3.0 * s2
    h11 = (s3 - s2) * h
    for c in range(3):
        out[c] = (h00 * states[j, c] + h10 * states[j, 3 + c]
                  + h01 * states[j + 1, c] + h11 * states[j + 1, 3 + c])
        out[3 + c] = (h00 * states[j, 3 + c] + h10 * accelerations[j, c]
                      + h01 * states[j + 1, 3 + c] + h11 * accelerations[j + 1, c])
