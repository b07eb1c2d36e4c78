"""The paper's open-loop length laws, flown through the env's actions (no thrust).

Each law reads the time from the observation (its last component is the fraction of the
horizon left) and the waypoints of the scenario's ``task.length_schedule``, and commands the
law's reel rate; the thrust components (the last three) are 0.

- :class:`ConstantLengthPolicy`: the reels stay at rest.
- :class:`LinearLawPolicy`: Eq. 26, l = l_k + lambda_C (t - t_k) on each leg until the leg's
  waypoint length; by default lambda_C = Delta l/Delta t of the leg (the static scenario's
  10 -> 50 km in 51.79 d is the paper's lambda_C = 3e-5 eps*ell*n = 8.94e-3 m/s).
- :class:`ExponentialLawPolicy`: Eq. 27, l = l_k exp(lambda (tau - tau_k)) on each leg; by
  default lambda = ln(l_{k+1}/l_k)/Delta tau (+0.3 for HaloDeployment, -0.3 for
  HaloRetrieval).

**Timing of the command.**  Over an interval [t, t + dt] the env's reel rate ramps linearly
from its present rate to the command, so the reel's rate history is the piecewise-linear
interpolant of the commands.  The laws command the law's rate at t + ``lead_fraction`` dt.

- ``lead_fraction = 0.5`` (default): the reel's rate is the law's rate delayed by dt/2
  (exactly so for a law of constant or linear rate), so the length follows the law with a
  half-interval lag, l(t) ~ l_law(t - dt/2), including the start from rest: on
  HaloRetrieval the formation ends at 50.05 m, 3068 n.
- ``lead_fraction = 1.0``: the law's rate at the end of the interval.  The reel's rate then
  equals the law's at every control instant after the first, but the first interval's ramp
  from rest loses l'_law(0) dt/2 of length for good (1.29 m at 500 m on HaloRetrieval: the
  formation ends at 51.2 m and 2917 n instead of 3068 n).

The law itself (l and l' of Eqs. 26/27 on a leg) is :func:`tether_gym.physics.laws.ramp`,
the one implementation the physics, the env's schedule and these policies share; this module
only converts metres and days at its boundary.

After the last waypoint the commanded rate is 0.  ``length_feedback_gain`` (default 0: pure
open loop) adds gain (l_law(t) - l)/dt, l decoded from the observation.
"""

from __future__ import annotations

import math
from abc import abstractmethod

import numpy as np

from tether_gym.agents.base import Policy, observation_decoder
from tether_gym.envs import core
from tether_gym.envs.config import ScenarioConfig
from tether_gym.physics import units
from tether_gym.physics.laws import SEG_EXP, SEG_POLY, ramp

__all__ = ["LAWS", "ConstantLengthPolicy", "ExponentialLawPolicy", "LengthLawPolicy",
           "LinearLawPolicy"]

SECONDS_PER_DAY = units.SECONDS_PER_DAY


def _waypoints(cfg: ScenarioConfig) -> tuple[np.ndarray, np.ndarray]:
    """(times [days] (K,), lengths [m] (K, N)) of the scenario's schedule."""
    sched = cfg.task.length_schedule
    t = np.array([float(w[0]) for w in sched])
    lengths = np.array([[float(x) for x in w[1]] for w in sched])
    return t, lengths


class ConstantLengthPolicy(Policy):
    """Reels at rest and no thrust: every action is 0.

    Args:
        cfg: the scenario.
    """

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return np.zeros((obs.shape[0], self.action_size))


class LengthLawPolicy(Policy):
    """Open-loop reel commands of a piecewise law, one leg per pair of waypoints.

    Each leg k of tether i runs from ``t_start[k, i]`` to ``t_end[k, i]`` [days], from
    ``l_start[k, i]`` to ``l_end[k, i]`` [m].  Leg k starts at the later of its waypoint's
    time and the end of leg k - 1 (a law faster than the schedule waits at each waypoint, a
    slower one starts the next leg late); outside every leg the law's rate is 0.

    Args:
        cfg: the scenario.
        lead_fraction: the command is the law's rate at t + lead_fraction x dt (module doc).
        length_feedback_gain: >= 0; adds gain (l_law(t) - l)/dt [m/s] (0: pure open loop).
    """

    def __init__(self, cfg: ScenarioConfig, *, lead_fraction: float = 0.5,
                 length_feedback_gain: float = 0.0):
        super().__init__(cfg)
        if not (math.isfinite(lead_fraction) and 0.0 <= lead_fraction <= 2.0):
            raise ValueError(f"lead_fraction = {lead_fraction!r} is out of range: allowed [0, 2] "
                             "control intervals")
        if not (math.isfinite(length_feedback_gain) and 0.0 <= length_feedback_gain <= 2.0):
            raise ValueError(f"length_feedback_gain = {length_feedback_gain!r} is out of range: "
                             "allowed [0, 2] (0: open loop; 1 removes the error in one interval)")
        self.lead_fraction = float(lead_fraction)
        self.length_feedback_gain = float(length_feedback_gain)
        self.dt_days = cfg.task.control_interval_days
        self.max_reel_rate_m_s = cfg.actuators.max_reel_rate_m_s
        self._decoder = observation_decoder(cfg)
        wt, wl = _waypoints(cfg)
        n_legs = max(len(wt) - 1, 0)
        n = self.n_tethers
        self.t_start = np.zeros((n_legs, n))
        self.t_end = np.zeros((n_legs, n))
        self.l_start = wl[:-1].copy() if n_legs else np.zeros((0, n))
        self.l_end = wl[1:].copy() if n_legs else np.zeros((0, n))
        self.param = np.zeros((n_legs, n))
        self.l_initial = wl[0].copy()
        prev_end = np.full(n, wt[0])
        for k in range(n_legs):
            start = np.maximum(wt[k], prev_end)
            duration, param = self._leg(wl[k], wl[k + 1], wt[k + 1] - wt[k])
            self.t_start[k] = start
            self.t_end[k] = start + duration
            self.param[k] = param
            prev_end = self.t_end[k]

    @abstractmethod
    def _leg(self, l0: np.ndarray, l1: np.ndarray, dt_days: float
             ) -> tuple[np.ndarray, np.ndarray]:
        """(duration [days] (N,), parameter (N,)) of the leg l0 -> l1 [m] scheduled in dt_days."""

    @abstractmethod
    def _profile(self, k: int, s_days: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(length [m], rate [m/s]) of leg k at s_days (B, N) since its start."""

    # -- the law -----------------------------------------------------------------------------
    def rate_m_s(self, t_days) -> np.ndarray:
        """The law's rate l'_law(t) [m/s], (B, N) for t_days (B,); 0 outside every leg."""
        t = np.atleast_1d(np.asarray(t_days, dtype=np.float64))[:, None]
        out = np.zeros((t.shape[0], self.n_tethers))
        for k in range(self.t_start.shape[0]):
            inside = (t >= self.t_start[k]) & (t < self.t_end[k])
            if inside.any():
                _, rate = self._profile(k, np.clip(t - self.t_start[k], 0.0, None))
                out = np.where(inside, rate, out)
        return out

    def length_m(self, t_days) -> np.ndarray:
        """The law's length l_law(t) [m], (B, N) for t_days (B,)."""
        t = np.atleast_1d(np.asarray(t_days, dtype=np.float64))[:, None]
        out = np.broadcast_to(self.l_initial, (t.shape[0], self.n_tethers)).copy()
        for k in range(self.t_start.shape[0]):
            started = t >= self.t_start[k]
            if started.any():
                s = np.clip(t, self.t_start[k], self.t_end[k]) - self.t_start[k]
                length, _ = self._profile(k, s)
                length = np.where(t >= self.t_end[k], self.l_end[k], length)
                out = np.where(started, length, out)
        return out

    def commanded_rate_m_s(self, obs: np.ndarray) -> np.ndarray:
        """Reel commands [m/s] (B, N) for observations (B, D), before scaling and clipping."""
        t = self._decoder.time_days(obs)
        rate = self.rate_m_s(t + self.lead_fraction * self.dt_days)
        if self.length_feedback_gain > 0.0:
            length = self._decoder.decode(obs).tether_length_m
            rate = rate + self.length_feedback_gain * (self.length_m(t) - length) \
                / (self.dt_days * SECONDS_PER_DAY)
        return rate

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        a = np.zeros((obs.shape[0], self.action_size))
        a[:, :self.n_tethers] = core.reel_actions(
            self.cfg, self.commanded_rate_m_s(obs),
            self._decoder.decode(obs).tether_length_m, self._decoder.time_days(obs))
        return a


class LinearLawPolicy(LengthLawPolicy):
    """Eq. 26, l = l_k + lambda_C (t - t_k) on each leg, then held at the waypoint's length.

    Args:
        cfg: the scenario (its waypoints; the interpolation setting is not used).
        rate_m_s: |lambda_C| [m/s] for every leg, its sign the leg's direction; None: each
            leg's Delta l/Delta t (the schedule's own linear interpolation).
        lead_fraction, length_feedback_gain: see :class:`LengthLawPolicy`.
    """

    def __init__(self, cfg: ScenarioConfig, rate_m_s: float | None = None, *,
                 lead_fraction: float = 0.5, length_feedback_gain: float = 0.0):
        if rate_m_s is not None and not (math.isfinite(rate_m_s) and rate_m_s > 0.0):
            raise ValueError(f"rate_m_s = {rate_m_s!r} must be a finite speed > 0 m/s "
                             "(the sign of each leg comes from its waypoints), or None")
        self.rate_override_m_s = None if rate_m_s is None else float(rate_m_s)
        super().__init__(cfg, lead_fraction=lead_fraction,
                         length_feedback_gain=length_feedback_gain)

    def _leg(self, l0, l1, dt_days):
        dl = l1 - l0
        if self.rate_override_m_s is None:
            return np.full_like(l0, dt_days), dl / (dt_days * SECONDS_PER_DAY)
        rate = np.sign(dl) * self.rate_override_m_s
        return np.abs(dl) / self.rate_override_m_s / SECONDS_PER_DAY, rate

    def _profile(self, k, s_days):
        length, rate, _ = ramp(SEG_POLY, self.l_start[k], self.param[k], 0.0,
                               s_days * SECONDS_PER_DAY)
        return length, rate


class ExponentialLawPolicy(LengthLawPolicy):
    """Eq. 27, l = l_k exp(lambda (tau - tau_k)) on each leg, then held at the waypoint's length.

    Args:
        cfg: the scenario (its waypoints; the interpolation setting is not used).
        lam_per_tau: |lambda| [1/tau] (tau = n t, 58.13 days) for every leg, its sign the
            leg's direction; None: each leg's ln(l_{k+1}/l_k)/Delta tau (the schedule's own
            exponential interpolation: +0.3 on HaloDeployment, -0.3 on HaloRetrieval).
        lead_fraction, length_feedback_gain: see :class:`LengthLawPolicy`.
    """

    def __init__(self, cfg: ScenarioConfig, lam_per_tau: float | None = None, *,
                 lead_fraction: float = 0.5, length_feedback_gain: float = 0.0):
        if lam_per_tau is not None and not (math.isfinite(lam_per_tau) and lam_per_tau > 0.0):
            raise ValueError(f"lam_per_tau = {lam_per_tau!r} must be a finite exponent > 0 "
                             "(per tau; the sign of each leg comes from its waypoints), or None")
        self.lam_override = None if lam_per_tau is None else float(lam_per_tau)
        super().__init__(cfg, lead_fraction=lead_fraction,
                         length_feedback_gain=length_feedback_gain)

    def _leg(self, l0, l1, dt_days):
        log_ratio = np.log(l1 / l0)
        if self.lam_override is None:
            return np.full_like(l0, dt_days), log_ratio / units.days_to_tau(dt_days)
        lam = np.sign(log_ratio) * self.lam_override
        return units.tau_to_days(np.abs(log_ratio) / self.lam_override), lam

    def lam_per_tau(self) -> np.ndarray:
        """The exponents lambda [1/tau] of the legs, (K-1, N)."""
        return self.param.copy()

    def _profile(self, k, s_days):
        length, rate_per_tau, _ = ramp(SEG_EXP, self.l_start[k], self.param[k], 0.0,
                                       units.days_to_tau(s_days))
        return length, rate_per_tau * units.N_RAD_S


#: The open-loop laws by name (``agents.evaluate`` accepts these names).
LAWS: dict[str, type[Policy]] = {
    "constant": ConstantLengthPolicy,
    "linear": LinearLawPolicy,
    "exponential": ExponentialLawPolicy,
}
