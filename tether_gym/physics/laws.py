"""Prescribed tether-length laws l_i(tau) with their first two derivatives.

All lengths in S_L units (eps*ell), time in tau.  Every built-in law is
piecewise smooth with switch times known in closed form (the instant a final
length is reached); the propagators stop exactly at those instants, so the
jump in l'' (and in l' for the linear law) is never stepped across.

Compiled segments
-----------------
Between two switches each tether's profile is one *segment*, a row of five
numbers ``(kind, t_ref, l_ref, p1, p2)``:

* ``kind == 0`` (polynomial): l = l_ref + p1 dt + p2 dt^2 / 2, dt = tau - t_ref
* ``kind == 1`` (exponential): l = l_ref exp(p1 dt)

A law returns, for a time span, the list of (t_start, t_end, segments[N, 5])
pieces; :func:`eval_segments` evaluates them inside compiled code.  The environment's reel
actuator (:mod:`tether_gym.envs.core`) builds one such segment per control interval.

The one implementation of Eqs. 26 and 27
----------------------------------------
:func:`ramp` is the law itself, l(s) and l'(s) a time s after the start of a leg, in a plain
Python form (numpy arrays or floats) and a compiled form (:func:`ramp_nb`, the same source
compiled by numba) side by side.  Everything that evaluates a law goes through it: the
segments (:func:`eval_segments`), the env's schedule between waypoints
(:func:`waypoint_lengths`, which the reward and the success criterion read) and the SI
policies of :mod:`tether_gym.agents.laws` (which convert metres and days at their boundary).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

SEG_POLY = 0
SEG_EXP = 1


def ramp(kind, l0, p1, p2, s):
    """(l, l', l'') a time s after the start of a leg that starts at length l0.

    ``kind`` :data:`SEG_EXP`: Eq. 27, l = l0 exp(p1 s) (p1 = lambda_e; p2 unused).
    ``kind`` :data:`SEG_POLY`: l = l0 + s (p1 + p2 s / 2); with p2 = 0 this is Eq. 26,
    l = l0 + lambda_C s (p1 = lambda_C), and p2 is the reel actuator's constant l''.

    Units are the caller's (the physics uses eps*ell and tau); floats or numpy arrays that
    broadcast (``kind`` a scalar).  :func:`ramp_nb` is the same function compiled.
    """
    if kind == SEG_EXP:
        v = l0 * np.exp(p1 * s)
        return v, p1 * v, p1 * p1 * v
    return l0 + s * (p1 + 0.5 * p2 * s), p1 + p2 * s, p2 + 0.0 * s


#: :func:`ramp` compiled (scalars; numpy's exp is math.exp there).
ramp_nb = njit(cache=True)(ramp)


@njit(cache=True)
def eval_segments(seg, t, l, ld, ldd):
    """Evaluate segments (N, 5) at time t into l, ld, ldd (N,)."""
    for i in range(seg.shape[0]):
        l[i], ld[i], ldd[i] = ramp_nb(seg[i, 0], seg[i, 2], seg[i, 3], seg[i, 4],
                                      t - seg[i, 1])


@njit(cache=True)
def waypoint_lengths(wt, wl, interp, t, sched, target):
    """The schedule's lengths at t into ``sched`` (N,) and the next waypoint's into
    ``target``: between waypoints (wt (K,) [tau], wl (K, N)) Eq. 26 (interp 0) or Eq. 27
    (interp 1) over the leg, parametrised by the leg's fraction (so each waypoint is hit
    exactly); held at the last waypoint after it."""
    k_last = wt.shape[0] - 1
    n = wl.shape[1]
    if t >= wt[k_last]:
        for i in range(n):
            sched[i] = wl[k_last, i]
            target[i] = wl[k_last, i]
        return
    k = 0
    while wt[k + 1] <= t:
        k += 1
    frac = (t - wt[k]) / (wt[k + 1] - wt[k])
    for i in range(n):
        a = wl[k, i]
        b = wl[k + 1, i]
        if interp == 1:
            sched[i] = ramp_nb(SEG_EXP, a, math.log(b / a), 0.0, frac)[0]
        else:
            sched[i] = ramp_nb(SEG_POLY, a, b - a, 0.0, frac)[0]
        target[i] = b


def _positive_lengths(value, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array of lengths, got {value!r}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError(f"{name} must be finite and > 0 (units eps*ell), got {arr}")
    return arr


class LengthLaw:
    """Base class: a prescribed length history for N tethers."""

    n_tethers: int

    def evaluate(self, tau: float):
        """(l, l', l'') arrays of length N at time tau."""
        raise NotImplementedError

    def switch_times(self) -> np.ndarray:
        """Absolute times tau at which the law changes form (sorted)."""
        return np.empty(0)

    def pieces(self, t0: float, t1: float):
        """Smooth pieces of [t0, t1]: list of (ta, tb, segments (N, 5))."""
        raise NotImplementedError

    @property
    def compiled(self) -> bool:
        """True when the law has compiled segments (usable by the fast propagator)."""
        return True

    def _split(self, t0: float, t1: float):
        cuts = [t for t in self.switch_times() if t0 < t < t1]
        edges = [t0, *cuts, t1]
        return list(zip(edges[:-1], edges[1:], strict=True))


class ConstantLength(LengthLaw):
    """l_i(tau) = l0_i (stationkeeping)."""

    def __init__(self, l0):
        self.l0 = _positive_lengths(l0, "l0")

    @property
    def n_tethers(self) -> int:
        return self.l0.size

    def evaluate(self, tau: float):
        z = np.zeros_like(self.l0)
        return self.l0.copy(), z, z.copy()

    def segments_at(self, tau: float) -> np.ndarray:
        seg = np.zeros((self.n_tethers, 5))
        seg[:, 2] = self.l0
        return seg

    def pieces(self, t0: float, t1: float):
        return [(t0, t1, self.segments_at(t0))]


class _RampLaw(LengthLaw):
    """Common machinery of the linear and exponential laws (hold at l_final)."""

    def __init__(self, l0, rate, l_final, t_start: float = 0.0):
        self.l0 = _positive_lengths(l0, "l0")
        n = self.l0.size
        self.l_final = _positive_lengths(np.broadcast_to(l_final, (n,)), "l_final")
        rate = np.broadcast_to(np.asarray(rate, dtype=np.float64), (n,)).copy()
        if not np.all(np.isfinite(rate)):
            raise ValueError(f"rate must be finite, got {rate}")
        if not math.isfinite(t_start):
            raise ValueError(f"t_start must be finite, got {t_start}")
        direction = np.sign(self.l_final - self.l0)
        bad = (direction != 0) & (np.sign(rate) != direction)
        if np.any(bad):
            raise ValueError(
                f"rate {rate} must have the sign of l_final - l0 ({self.l_final - self.l0}): "
                "positive to deploy, negative to retrieve"
            )
        self.rate = rate
        self.t_start = float(t_start)
        self.duration = self._durations()

    @property
    def n_tethers(self) -> int:
        return self.l0.size

    def switch_times(self) -> np.ndarray:
        t = self.t_start + self.duration
        return np.unique(np.concatenate([[self.t_start], t[self.duration > 0]]))

    def evaluate(self, tau: float):
        seg = self.segments_at(tau)
        l = np.empty(self.n_tethers)
        ld = np.empty(self.n_tethers)
        ldd = np.empty(self.n_tethers)
        eval_segments(seg, float(tau), l, ld, ldd)
        return l, ld, ldd

    def segments_at(self, tau: float) -> np.ndarray:
        """Segments valid at tau (the piece containing tau, right-continuous)."""
        seg = np.zeros((self.n_tethers, 5))
        dt = tau - self.t_start
        moving = (dt >= 0.0) & (dt < self.duration)
        done = dt >= self.duration
        seg[:, 1] = self.t_start
        seg[:, 2] = np.where(done, self.l_final, self.l0)
        self._moving_segments(seg, moving)
        return seg

    def pieces(self, t0: float, t1: float):
        return [(ta, tb, self.segments_at(0.5 * (ta + tb))) for ta, tb in self._split(t0, t1)]


class LinearLaw(_RampLaw):
    """Eq. (26): l = l0 + lambda_C (tau - t_start), l' = lambda_C, l'' = 0, held at l_final.

    Args:
        l0: initial lengths (eps*ell), length N.
        rate: lambda_C (eps*ell per tau), scalar or length N; its sign must be
            that of l_final - l0.
        l_final: lengths at which each tether stops (held afterwards).
        t_start: tau at which reeling starts (lengths l0 before).
    """

    def _durations(self):
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(self.l_final != self.l0, (self.l_final - self.l0) / self.rate, 0.0)
        return d

    def _moving_segments(self, seg, moving):
        seg[moving, 3] = self.rate[moving]


class ExponentialLaw(_RampLaw):
    """Eq. (27): l = l0 exp(lambda_e (tau - t_start)), held at l_final.

    Args:
        l0: initial lengths (eps*ell).
        rate: lambda_e (1/tau); positive deploys, negative retrieves.
        l_final: lengths at which each tether stops.
        t_start: tau at which reeling starts.
    """

    def _durations(self):
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(
                self.l_final != self.l0, np.log(self.l_final / self.l0) / self.rate, 0.0
            )
        return d

    def _moving_segments(self, seg, moving):
        seg[moving, 0] = SEG_EXP
        seg[moving, 3] = self.rate[moving]


class CallableLaw(LengthLaw):
    """Any user law: ``fn(tau) -> (l, l', l'')`` arrays of length N.

    ``switch_times`` (optional) lists instants where the law is not smooth, so
    the reference propagator stops there.  Callable laws run only in the
    reference propagator (they are Python, not compiled).
    """

    def __init__(self, fn: Callable, n_tethers: int, switch_times=()):
        if not callable(fn):
            raise ValueError(f"fn must be callable, got {fn!r}")
        self.fn = fn
        self._n = int(n_tethers)
        if self._n < 1:
            raise ValueError(f"n_tethers must be >= 1, got {n_tethers}")
        self._switch = np.sort(np.asarray(switch_times, dtype=np.float64))

    @property
    def n_tethers(self) -> int:
        return self._n

    @property
    def compiled(self) -> bool:
        return False

    def switch_times(self) -> np.ndarray:
        return self._switch

    def evaluate(self, tau: float):
        out = self.fn(tau)
        try:
            l, ld, ldd = (np.asarray(v, dtype=np.float64).reshape(self._n) for v in out)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"length law must return (l, l', l'') arrays of length {self._n}"
            ) from exc
        if not (np.all(np.isfinite(l)) and np.all(np.isfinite(ld)) and np.all(np.isfinite(ldd))):
            raise ValueError(f"length law returned non-finite values at tau={tau}")
        if np.any(l <= 0.0):
            raise ValueError(f"length law returned l <= 0 at tau={tau}: {l}")
        return l, ld, ldd

    def pieces(self, t0: float, t1: float):
        return [(ta, tb, None) for ta, tb in self._split(t0, t1)]
