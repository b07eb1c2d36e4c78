"""Propagators of the formation: a fast compiled one and a scipy reference one.

Both integrate the internal state of :mod:`tether_gym.physics.eom` (parent
position/velocity and each tether's unit vector u_i with u_i') through the one
compiled right-hand side :func:`tether_gym.physics.eom.formation_rhs`, and both
stop exactly at the switch times of the length law (:mod:`.laws`), so the jump
of l'' when a tether reaches its final length is never stepped across.

* :func:`propagate_reference`: scipy's DOP853 (``solve_ivp``), tolerances down
  to rtol 1e-13, optional slack events; for reproductions and tests.
* :func:`propagate_fast` (and :func:`dop853_interval`, its compiled core): an
  explicit Dormand–Prince 8(5,3) pair (the same tableau as scipy's DOP853) written
  in numba, with
  scipy's error norm and step-size controller, run entirely in compiled code.
  The step adapts to the spin: at 3000 n a step is ~100x shorter than at 30 n.
  After every accepted step the tether unit vectors are projected back onto
  |u| = 1, u.u' = 0 (the exact flow preserves both; projection removes
  round-off drift over millions of steps).  The one batch layer over it is the
  environment's, :class:`tether_gym.envs.core.FormationBatch`: B formations, one
  :func:`dop853_interval` call each per control interval, threads via numba ``prange``.

Accuracy of the fast propagator at its defaults (rtol 1e-12, atol 1e-14) is
measured against the reference one by ``benchmarks/bench_physics.py``; see the
README for the numbers.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp
from scipy.integrate._ivp import dop853_coefficients as _dop

from . import eom
from .laws import LengthLaw, eval_segments

DEFAULT_RTOL = 1e-12
DEFAULT_ATOL = 1e-14

_NS = _dop.N_STAGES  # 12
_A = np.ascontiguousarray(_dop.A[:_NS, :_NS])
_B = np.ascontiguousarray(_dop.B)
_C = np.ascontiguousarray(_dop.C[:_NS])
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)

STATUS_MAX_STEPS = 10
STATUS_STEP_UNDERFLOW = 11


@njit(cache=True)
def _f(t, y, seg, mu, fp, fsub, model, l, ld, ldd, out, tens):
    eval_segments(seg, t, l, ld, ldd)
    for i in range(l.shape[0]):
        if not (l[i] > 0.0):
            return eom.STATUS_NONFINITE
    return eom.formation_rhs(y, l, ld, ldd, mu, fp, fsub, model, out, tens)


@njit(cache=True)
def _project(y, n_sub):
    for i in range(n_sub):
        b = 6 + 6 * i
        nrm = math.sqrt(y[b] ** 2 + y[b + 1] ** 2 + y[b + 2] ** 2)
        for k in range(3):
            y[b + k] /= nrm
        dot = y[b] * y[b + 3] + y[b + 1] * y[b + 4] + y[b + 2] * y[b + 5]
        for k in range(3):
            y[b + 3 + k] -= dot * y[b + k]


#: The ``geometry`` argument of :func:`dop853_interval` that tracks nothing (from Python; a
#: compiled caller passes its own ``np.empty(0)``: numba freezes global arrays read-only).
NO_GEOMETRY = np.empty(0)


@njit(cache=True)
def _hermite_extrema(p0, m0, p1, m1, h):
    """(min, max) over [0, h] of the cubic Hermite interpolant of values p0, p1 and
    derivatives m0, m1 at the ends (the extrema are at the ends or at the real roots of its
    quadratic derivative inside the step)."""
    # p(s) = p0 + c1 s + c2 s^2 + c3 s^3, s in [0, 1]
    c1 = h * m0
    c2 = 3.0 * (p1 - p0) - h * (2.0 * m0 + m1)
    c3 = 2.0 * (p0 - p1) + h * (m0 + m1)
    lo = min(p0, p1)
    hi = max(p0, p1)
    # p'(s) = c1 + 2 c2 s + 3 c3 s^2
    a = 3.0 * c3
    b = 2.0 * c2
    if abs(a) > 1e-300:
        disc = b * b - 4.0 * a * c1
        if disc >= 0.0:
            sq = math.sqrt(disc)
            q = -0.5 * (b + math.copysign(sq, b))
            for r in (q / a, c1 / q if q != 0.0 else -1.0):
                if 0.0 < r < 1.0:
                    v = p0 + r * (c1 + r * (c2 + r * c3))
                    lo = min(lo, v)
                    hi = max(hi, v)
    elif abs(b) > 1e-300:
        r = -c1 / b
        if 0.0 < r < 1.0:
            v = p0 + r * (c1 + r * c2)
            lo = min(lo, v)
            hi = max(hi, v)
    return lo, hi


@njit(cache=True)
def _wrap_pi(a):
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@njit(cache=True)
def _spacing_and_rate(y, i, j, n_sub):
    """Spacing error theta_j - theta_i - 2 pi/N (wrapped) and its rate, from the state."""
    a = 6 + 6 * i
    b = 6 + 6 * j
    si = max(y[a] ** 2 + y[a + 1] ** 2, 1e-24)
    sj = max(y[b] ** 2 + y[b + 1] ** 2, 1e-24)
    th_i = math.atan2(y[a + 1], y[a])
    th_j = math.atan2(y[b + 1], y[b])
    rate_i = (y[a] * y[a + 4] - y[a + 1] * y[a + 3]) / si
    rate_j = (y[b] * y[b + 4] - y[b + 1] * y[b + 3]) / sj
    return _wrap_pi(th_j - th_i - 2.0 * math.pi / n_sub), rate_j - rate_i


@njit(cache=True)
def _separation_and_rate(y, l, ld, i, j):
    """|l_i u_i - l_j u_j| between subsatellites i and j, and its rate."""
    a = 6 + 6 * i
    b = 6 + 6 * j
    r2 = 0.0
    rr = 0.0
    for c in range(3):
        d = l[i] * y[a + c] - l[j] * y[b + c]
        dd = ld[i] * y[a + c] + l[i] * y[a + 3 + c] - ld[j] * y[b + c] - l[j] * y[b + 3 + c]
        r2 += d * d
        rr += d * dd
    r = math.sqrt(r2)
    return r, (rr / r if r > 0.0 else 0.0)


@njit(cache=True)
def init_geometry(y, l, geometry):
    """Geometry extremes (see :func:`track_geometry`) of the single state y."""
    n_sub = l.shape[0]
    for i in range(n_sub):
        geometry[i] = abs(y[6 + 6 * i + 2])
    sp = 0.0
    sep = math.inf
    if n_sub > 1:
        for i in range(n_sub):
            e, _ = _spacing_and_rate(y, i, (i + 1) % n_sub, n_sub)
            sp = max(sp, abs(e))
            for j in range(i + 1, n_sub):
                r, _ = _separation_and_rate(y, l, l, i, j)
                sep = min(sep, r)
    geometry[n_sub] = sp
    geometry[n_sub + 1] = sep


@njit(cache=True)
def track_geometry(y0, l0, ld0, y1, l1, ld1, h, geometry):
    """Update the extremes of the formation's geometry with one step from y0 to y1 (span h).

    ``geometry`` (N + 2,): max |u_z,i| per tether (|phi_i - 90 deg| = asin |u_z,i|), the
    largest |theta_{i+1} - theta_i - 2 pi/N| (wrapped; rad) and the smallest separation
    |l_i u_i - l_j u_j| of two subsatellites (eps ell).  Each is taken at the step's end and
    between its ends on the cubic Hermite interpolant of the value and its rate at both ends
    (the rates come from the state: u_i' is part of it), which is O(h^4) accurate: the
    extremes of a fast spin between integrator steps are not missed.
    """
    n_sub = l1.shape[0]
    for i in range(n_sub):
        k = 6 + 6 * i + 2
        lo, hi = _hermite_extrema(y0[k], y0[k + 3], y1[k], y1[k + 3], h)
        geometry[i] = max(geometry[i], max(abs(lo), abs(hi)))
    if n_sub > 1:
        for i in range(n_sub):
            j = (i + 1) % n_sub
            e0, r0 = _spacing_and_rate(y0, i, j, n_sub)
            e1, r1 = _spacing_and_rate(y1, i, j, n_sub)
            e1u = e0 + _wrap_pi(e1 - e0)  # continuous across the wrap
            lo, hi = _hermite_extrema(e0, r0, e1u, r1, h)
            if lo < -math.pi or hi > math.pi:
                geometry[n_sub] = math.pi  # the interpolant passes the antipode
            else:
                geometry[n_sub] = max(geometry[n_sub], max(abs(lo), abs(hi)))
            for jj in range(i + 1, n_sub):
                s0, q0 = _separation_and_rate(y0, l0, ld0, i, jj)
                s1, q1 = _separation_and_rate(y1, l1, ld1, i, jj)
                lo, _ = _hermite_extrema(s0, q0, s1, q1, h)
                geometry[n_sub + 1] = min(geometry[n_sub + 1], max(lo, 0.0))


@njit(cache=True)
def _initial_step(y, n_sub, t_span):
    """A first step of ~1/50 of a tether revolution (the controller refines it)."""
    wmax = 0.0
    for i in range(n_sub):
        b = 6 + 6 * i
        w = math.sqrt(y[b + 3] ** 2 + y[b + 4] ** 2 + y[b + 5] ** 2)
        wmax = max(wmax, w)
    return min(t_span, 0.1 / (1.0 + wmax))


@njit(cache=True)
def dop853_interval(
    y, t0, t1, seg, mu, fp, fsub, model, rtol, atol, h, max_steps, project, tens_min, tens_end,
    geometry,
):
    """Advance y (in place) from t0 to t1 on one smooth piece of the length law.

    Args:
        y: internal state (6+6N), overwritten with the state at t1.
        seg: length-law segments (N, 5) valid on [t0, t1] (see laws.py).
        mu, fp, fsub, model: as in eom.formation_rhs.
        rtol, atol: tolerances of scipy's DOP853 error norm.
        h: suggested first step (<= 0: estimate from the spin).
        max_steps: give up (status STATUS_MAX_STEPS) after this many steps.
        project: renormalise u_i and u_i' after each accepted step.
        tens_min: (N,) overwritten with the minimum tension at step ends.
        tens_end: (N,) overwritten with the tensions at t1.
        geometry: (N + 2,) array, overwritten with the extremes of the formation's
            geometry over the interval (:func:`track_geometry`): max |u_z,i| per tether,
            the largest |spacing error| and the smallest subsatellite separation, taken at
            t0, at every accepted step's end and between them on the cubic Hermite
            interpolant of each step.  Empty (``NO_GEOMETRY``): not tracked.

    Returns:
        (h_next, n_steps, n_rejected, status); status 0 is success.
    """
    n = y.shape[0]
    n_sub = mu.shape[0]
    K = np.empty((_NS + 1, n))
    ytmp = np.empty(n)
    ynew = np.empty(n)
    l = np.empty(n_sub)
    ld = np.empty(n_sub)
    ldd = np.empty(n_sub)
    tens = np.empty(n_sub)
    span = t1 - t0
    if span <= 0.0:
        st = _f(t0, y, seg, mu, fp, fsub, model, l, ld, ldd, K[0], tens)
        for i in range(n_sub):
            tens_min[i] = tens[i]
            tens_end[i] = tens[i]
        return h, 0, 0, st
    st = _f(t0, y, seg, mu, fp, fsub, model, l, ld, ldd, K[0], tens)
    if st != 0:
        return h, 0, 0, st
    for i in range(n_sub):
        tens_min[i] = tens[i]
        tens_end[i] = tens[i]
    track = geometry.shape[0] > 0
    if track:
        init_geometry(y, l, geometry)
        l_old = np.empty(n_sub)
        ld_old = np.empty(n_sub)
        y_old = np.empty(n)
    if not (h > 0.0):
        h = _initial_step(y, n_sub, span)
    t = t0
    n_steps = 0
    n_rej = 0
    rejected_last = False
    while t < t1:
        if n_steps >= max_steps:
            return h, n_steps, n_rej, STATUS_MAX_STEPS
        if h < 1e-14 * max(1.0, abs(t)):
            return h, n_steps, n_rej, STATUS_STEP_UNDERFLOW
        last = False
        if t + h >= t1 or t + 1.0001 * h >= t1:
            h_try = t1 - t
            last = True
        else:
            h_try = h
        # stages
        for s in range(1, _NS):
            for k in range(n):
                acc = 0.0
                for j in range(s):
                    acc += _A[s, j] * K[j, k]
                ytmp[k] = y[k] + h_try * acc
            st = _f(t + _C[s] * h_try, ytmp, seg, mu, fp, fsub, model, l, ld, ldd, K[s], tens)
            if st != 0:
                break
        if st == 0:
            for k in range(n):
                acc = 0.0
                for j in range(_NS):
                    acc += _B[j] * K[j, k]
                ynew[k] = y[k] + h_try * acc
            st = _f(t + h_try, ynew, seg, mu, fp, fsub, model, l, ld, ldd, K[_NS], tens)
        if st != 0:
            # a failed stage (non-finite): shrink and retry
            h = 0.25 * h_try
            n_rej += 1
            rejected_last = True
            continue
        # scipy's DOP853 error norm
        e5 = 0.0
        e3 = 0.0
        for k in range(n):
            sc = atol + rtol * max(abs(y[k]), abs(ynew[k]))
            a5 = 0.0
            a3 = 0.0
            for j in range(_NS + 1):
                a5 += _E5[j] * K[j, k]
                a3 += _E3[j] * K[j, k]
            a5 /= sc
            a3 /= sc
            e5 += a5 * a5
            e3 += a3 * a3
        if e5 == 0.0 and e3 == 0.0:
            err = 0.0
        else:
            err = abs(h_try) * e5 / math.sqrt((e5 + 0.01 * e3) * n)
        if err < 1.0:
            if err == 0.0:
                factor = 10.0
            else:
                factor = min(10.0, 0.9 * err ** (-1.0 / 8.0))
            if rejected_last:
                factor = min(1.0, factor)
            t_old = t
            t = t1 if last else t + h_try
            if track:
                for k in range(n):
                    y_old[k] = y[k]
                eval_segments(seg, t_old, l_old, ld_old, ldd)
            for k in range(n):
                y[k] = ynew[k]
            if project:
                _project(y, n_sub)
                st = _f(t, y, seg, mu, fp, fsub, model, l, ld, ldd, K[_NS], tens)
                if st != 0:
                    return h, n_steps, n_rej, st
            for k in range(n):
                K[0, k] = K[_NS, k]
            for i in range(n_sub):
                tens_min[i] = min(tens_min[i], tens[i])
                tens_end[i] = tens[i]
            if track:
                # l, ld hold the lengths at t (the last right-hand side was evaluated there)
                track_geometry(y_old, l_old, ld_old, y, l, ld, t - t_old, geometry)
            n_steps += 1
            if last and h_try < h:
                # a step shortened to land on t1 says little about the next one
                h = max(h, h_try * factor)
            else:
                h = h_try * factor
            rejected_last = False
        else:
            h = h_try * max(0.2, 0.9 * err ** (-1.0 / 8.0))
            n_rej += 1
            rejected_last = True
    return h, n_steps, n_rej, 0


# ----------------------------------------------------------------------------
# Python-level API
# ----------------------------------------------------------------------------


@dataclass
class Trajectory:
    """Result of a propagation (nondimensional).

    t: (T,) times tau; y: (T, 6+6N) internal states (see eom's state table);
    tension: (T, N) tensions T_i/(m_i n^2 eps ell) at those times;
    slack_times: times at which some tether's tension crossed zero (reference
    propagator with ``detect_slack``); n_steps: accepted steps (fast) or
    right-hand-side calls (reference); cpu_s: CPU time.
    """

    t: np.ndarray
    y: np.ndarray
    tension: np.ndarray
    mass_ratios: np.ndarray
    law: LengthLaw
    slack_times: list = field(default_factory=list)
    n_steps: int = 0
    cpu_s: float = 0.0
    equations: str = "corrected"

    def angles(self):
        """(q, qd) in the paper's angles at every output time."""
        return eom.unpack_state(self.y)

    def lengths(self):
        """(l, l', l'') at every output time, (T, N) each."""
        out = [self.law.evaluate(t) for t in self.t]
        return tuple(np.array(v) for v in zip(*out, strict=True))

    def spin_rate(self):
        """theta_i' (units of n), (T, N)."""
        _, qd = self.angles()
        n = self.mass_ratios.size
        return qd[:, 3 : 3 + n]


def _check_y0(y0, n_sub: int) -> np.ndarray:
    y0 = np.array(y0, dtype=np.float64)
    if y0.shape != (6 + 6 * n_sub,):
        raise ValueError(f"y0 must have length 6 + 6N = {6 + 6 * n_sub}, got shape {y0.shape}")
    if not np.all(np.isfinite(y0)):
        raise ValueError(f"y0 must be finite, got {y0}")
    u = y0[6:].reshape(n_sub, 6)[:, :3]
    if np.any(np.abs(np.linalg.norm(u, axis=1) - 1.0) > 1e-9):
        raise ValueError("y0: tether unit vectors u_i must have |u_i| = 1 (use eom.pack_state)")
    return y0


def _check_law(law: LengthLaw, n_sub: int) -> None:
    if not isinstance(law, LengthLaw):
        raise ValueError(f"law must be a LengthLaw (see tether_gym.physics.laws), got {law!r}")
    if law.n_tethers != n_sub:
        raise ValueError(f"law has {law.n_tethers} tethers but mass_ratios has N = {n_sub}")


def _check_parent_force(parent_force):
    if parent_force is None:
        return np.zeros(3)
    if callable(parent_force):
        return parent_force
    fp = np.asarray(parent_force, dtype=np.float64)
    if fp.shape != (3,) or not np.all(np.isfinite(fp)):
        raise ValueError(f"parent_force must be 3 finite numbers or a callable, got {parent_force}")
    return fp


def _check_sub_force(sub_force, n_sub: int) -> np.ndarray:
    if sub_force is None:
        return np.zeros((n_sub, 3))
    fs = np.asarray(sub_force, dtype=np.float64)
    if fs.shape != (n_sub, 3) or not np.all(np.isfinite(fs)):
        raise ValueError(f"sub_force must be ({n_sub}, 3) finite numbers (a force per unit "
                         f"subsatellite mass on each subsatellite), got {sub_force!r}")
    return np.ascontiguousarray(fs)


def _output_times(t0, t1, t_eval):
    if t_eval is None:
        return np.array([t0, t1])
    te = np.asarray(t_eval, dtype=np.float64)
    if te.ndim != 1 or te.size == 0 or np.any(np.diff(te) < 0) or te[0] < t0 or te[-1] > t1:
        raise ValueError(f"t_eval must be sorted and inside [{t0}, {t1}]")
    return te


def propagate_fast(
    y0,
    t_span,
    law: LengthLaw,
    mass_ratios,
    parent_force=None,
    equations: str = "corrected",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    t_eval=None,
    max_steps: int = 50_000_000,
    progress: Callable[[float], None] | None = None,
    sub_force=None,
) -> Trajectory:
    """Integrate the formation with the compiled DOP853 (see module docstring).

    Args:
        y0: internal initial state (eom.pack_state).
        t_span: (t0, t1) in tau.
        law: a compiled length law (ConstantLength, LinearLaw, ExponentialLaw).
        mass_ratios: mu_i, length N.
        parent_force: constant force on the parent per unit total mass (3,).
        equations: "corrected", "paper" or "paper-errata".
        rtol, atol: DOP853 tolerances.
        t_eval: output times (default: t0 and t1).
        progress: optional callback progress(fraction_done).
        sub_force: constant (N, 3) force per unit subsatellite mass on the subsatellites'
            tether coordinates (:func:`eom.formation_rhs`; a physical force F_i on
            subsatellite i is ``sub_force[i] = F_i/m_i`` plus F_i/m in ``parent_force``, as
            :func:`tether_gym.physics.srp.rhs_forces` builds it).
    """
    mu = eom.validate_mass_ratios(mass_ratios)
    n_sub = mu.size
    _check_law(law, n_sub)
    y = _check_y0(y0, n_sub)
    if not law.compiled:
        raise ValueError(
            "propagate_fast needs a compiled law; use propagate_reference for callables"
        )
    fp = _check_parent_force(parent_force)
    if callable(fp):
        raise ValueError("propagate_fast takes a constant parent_force; use propagate_reference")
    model = eom._equation_model(equations)
    t0, t1 = (float(v) for v in t_span)
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 >= t0):
        raise ValueError(f"t_span must be finite with t1 >= t0, got {t_span}")
    if not (0 < rtol < 1 and 0 < atol < 1):
        raise ValueError(f"rtol and atol must be in (0, 1), got {rtol}, {atol}")
    t_out = _output_times(t0, t1, t_eval)
    fsub = _check_sub_force(sub_force, n_sub)
    tmin = np.empty(n_sub)
    tend = np.empty(n_sub)
    # break points: law switches and output times
    pieces = law.pieces(t0, t1)
    ys = [None] * t_out.size
    tens = np.empty((t_out.size, n_sub))
    h = -1.0
    steps = 0
    cpu0 = time.process_time()
    k = 0
    while k < t_out.size and t_out[k] <= t0:
        _, tens[k] = eom.internal_rhs(y, *law.evaluate(t0), mu, fp, fsub, equations=equations)
        ys[k] = y.copy()
        k += 1
    for ta, tb, seg in pieces:
        cuts = [ta] + [t for t in t_out[k:] if ta < t < tb] + [tb]
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            h, ns, _, st = dop853_interval(
                y, a, b, seg, mu, fp, fsub, model, rtol, atol, h, max_steps, True, tmin, tend,
                NO_GEOMETRY,
            )
            steps += ns
            if st != 0:
                raise FloatingPointError(
                    f"fast propagator failed at tau={a:.6g} with status {st} "
                    "(1: printed equations singular at a pole, 2: non-finite, "
                    "10: too many steps, 11: step size underflow)"
                )
            while k < t_out.size and t_out[k] <= b:
                ys[k] = y.copy()
                tens[k] = tend
                k += 1
            if progress is not None:
                progress((b - t0) / max(t1 - t0, 1e-300))
    return Trajectory(
        t=t_out,
        y=np.array(ys),
        tension=tens,
        mass_ratios=mu,
        law=law,
        n_steps=steps,
        cpu_s=time.process_time() - cpu0,
        equations=equations,
    )


def propagate_reference(
    y0,
    t_span,
    law: LengthLaw,
    mass_ratios,
    parent_force=None,
    equations: str = "corrected",
    rtol: float = 1e-13,
    atol: float = 1e-15,
    t_eval=None,
    detect_slack: bool = True,
    progress: Callable[[float], None] | None = None,
    sub_force=None,
) -> Trajectory:
    """Integrate the formation with scipy's DOP853, stopping at law switches.

    Args:
        y0: internal initial state (eom.pack_state).
        t_span: (t0, t1) in tau.
        law: any LengthLaw, including CallableLaw.
        mass_ratios: mu_i.
        parent_force: None, a constant (3,), or a callable f(tau, y) -> (3,),
            force on the parent per unit total mass.
        equations: "corrected", "paper" or "paper-errata".
        rtol, atol: solve_ivp tolerances (the paper used 1e-13 / 1e-16).
        t_eval: output times (default: t0 and t1).
        detect_slack: record times where a tension crosses zero.
        progress: optional callback progress(fraction_done).
        sub_force: constant (N, 3) force per unit subsatellite mass (see
            :func:`propagate_fast`).
    """
    mu = eom.validate_mass_ratios(mass_ratios)
    n_sub = mu.size
    _check_law(law, n_sub)
    y = _check_y0(y0, n_sub)
    fp_arg = _check_parent_force(parent_force)
    model = eom._equation_model(equations)
    t0, t1 = (float(v) for v in t_span)
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 >= t0):
        raise ValueError(f"t_span must be finite with t1 >= t0, got {t_span}")
    t_out = _output_times(t0, t1, t_eval)
    fsub = _check_sub_force(sub_force, n_sub)
    l = np.empty(n_sub)
    ld = np.empty(n_sub)
    ldd = np.empty(n_sub)
    tens = np.empty(n_sub)
    nfev = [0]

    def lengths(t, seg):
        if seg is None:
            return law.evaluate(t)
        eval_segments(seg, t, l, ld, ldd)
        return l, ld, ldd

    def force(t, yy):
        return np.asarray(fp_arg(t, yy), dtype=np.float64) if callable(fp_arg) else fp_arg

    def make_rhs(seg):
        def rhs(t, yy):
            nfev[0] += 1
            dy = np.empty_like(yy)
            st = eom.formation_rhs(yy, *lengths(t, seg), mu, force(t, yy), fsub, model, dy, tens)
            if st != 0:
                raise FloatingPointError(
                    f"right-hand side failed at tau={t:.6g} with status {st} "
                    "(1: printed equations singular at a pole, 2: non-finite)"
                )
            return dy

        return rhs

    def make_slack(seg):
        def slack(t, yy):
            dy = np.empty_like(yy)
            eom.formation_rhs(yy, *lengths(t, seg), mu, force(t, yy), fsub, model, dy, tens)
            return float(tens.min())

        return slack

    cpu0 = time.process_time()
    ys_out = np.empty((t_out.size, y.size))
    tens_out = np.empty((t_out.size, n_sub))
    slack_times: list[float] = []
    for ta, tb, seg in law.pieces(t0, t1):
        sel = (t_out >= ta) & (t_out <= tb)
        events = [make_slack(seg)] if detect_slack else None
        if tb > ta:
            sol = solve_ivp(
                make_rhs(seg), (ta, tb), y, method="DOP853", rtol=rtol, atol=atol,
                dense_output=bool(np.any(sel)), events=events,
            )
            if sol.status != 0:
                raise FloatingPointError(f"reference propagator failed: {sol.message}")
            if detect_slack:
                slack_times.extend(float(v) for v in sol.t_events[0])
            if np.any(sel):
                ys_out[sel] = sol.sol(t_out[sel]).T
                ys_out[sel & (t_out == tb)] = sol.y[:, -1]
            y = sol.y[:, -1].copy()
        else:
            ys_out[sel] = y
        for k in np.flatnonzero(sel):
            dy = np.empty(y.size)
            eom.formation_rhs(ys_out[k], *lengths(t_out[k], seg), mu, force(t_out[k], ys_out[k]),
                              fsub, model, dy, tens)
            tens_out[k] = tens
        if progress is not None:
            progress((tb - t0) / max(t1 - t0, 1e-300))
    return Trajectory(
        t=t_out,
        y=ys_out,
        tension=tens_out,
        mass_ratios=mu,
        law=law,
        slack_times=sorted(set(slack_times)),
        n_steps=nfev[0],
        cpu_s=time.process_time() - cpu0,
        equations=equations,
    )

