"""Goal-conditioned reconfiguration: the goal distribution, the goal reward and its encodings.

A goal is per-tether lengths [m] and a mean spin theta' [n]: ``achieved_goal`` and
``desired_goal`` are ``(l_1, ..., l_N, spin)`` (float32, SI), Gymnasium-Robotics' convention.
Reeling keeps each tether's angular momentum h = l^2 (theta' + 1) (per unit mass, units of n
and eps*ell), so a payout by f leaves the inertial spin / f^2 and a retrieval multiplies it by
f^2; only the tidal torque changes h, on average by pumping (:mod:`tether_gym.physics.pumping`:
<dh/dtau> = (g/2) e l^2 (2 Omega - 1)/(Omega - 1) for a length modulation of depth e, g the
halo's U_xx - U_yy).  :func:`draw` therefore draws the goal's spin from the natural spin of its
lengths and what the pump supplies in the time drawn for it, and sets the episode's budget from
the reeling time and that pumping time (:class:`GoalConfig <tether_gym.envs.config.GoalConfig>`).

The reward of a step is the kernel's goal-free terms (plane, spacing, halo, effort, the alive
pay, a termination's penalty) plus three goal terms, all functions of (achieved, desired, info)
(:func:`goal_terms`), so that :func:`compute_reward` equals the env's reward for any goal HER
substitutes:

* ``reward_potential``: Phi(ag) - Phi(ag_prev), Phi = -goal_potential_budget x badness(ag, dg)
  (:func:`badness`), ag_prev carried in ``info["previous_achieved_goal"]``;
* ``reward_final``: goal_reached_budget / budget steps on each step at the goal while every
  constraint has held (``info["goal_constraints_held"]``);
* ``reward_success``: goal_success_bonus on the budget's last step
  (``info["goal_at_end"]``) at the goal with every constraint held.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tether_gym.physics import units

#: reward terms the goal sets (info keys); the others are the kernel's goal-free terms
GOAL_REWARD_KEYS = ("reward_potential", "reward_final", "reward_success")
#: the info keys compute_reward reads besides the reward terms
GOAL_INFO_KEYS = ("previous_achieved_goal", "goal_constraints_held", "goal_at_end",
                  "goal_budget_steps")
#: kinds of goal (info["goal_kind"]), for the panel's breakdown
GOAL_KINDS = ("deploy", "retrieve", "asymmetric", "spin change")
#: a goal is 'asymmetric' if its tethers' length changes differ by more than this ratio (else
#: 'deploy' or 'retrieve' if its mean length moves by more than this factor, else 'spin
#: change')
KIND_RATIO = 1.15
#: the smallest inertial spin the encodings take the logarithm of [n]
MIN_INERTIAL_SPIN = 0.1
#: draws before a start gives up looking for a goal in the distribution
MAX_DRAWS = 1000
#: the length the flat encoding's absolute goal lengths are relative to [m]
FLAT_LENGTH_REF_M = 100.0


@dataclass(frozen=True)
class Goal:
    """One episode's start and goal (SI)."""

    start_m: np.ndarray  # (N,)
    lengths_m: np.ndarray  # (N,)
    spin_nmean: float
    budget_days: float
    kind: str
    pump_days: float  # the pumping time the budget allows for
    reel_days: float  # the reeling time the budget allows for


def pump_rate_nd(omega: float, g_factor: float, depth: float) -> float:
    """<dh/dtau> per l^2 (nondimensional) of a modulation of depth e at inertial spin Omega:
    (g/2) e (2 Omega - 1)/(Omega - 1), g = 12 g_factor (:func:`physics.pumping.gain_closed_form`
    x 6), Omega taken at least 6 (below it the pendulum's gain differs; docs/physics.md)."""
    om = max(omega, 6.0)
    return 6.0 * g_factor * depth * (2.0 * om - 1.0) / (om - 1.0)


def pump_depth_limit(length_nd: float, spin_nmean: float, accel_out_nd: float) -> float:
    """The deepest modulation the reel's outward acceleration bound allows: l = L (1 - e
    sin 2 theta) needs |l''| = 4 e L theta'^2, and a wave clipped at the bound a carries a
    first harmonic of up to 4/pi x a, so e <= (4/pi) a / (4 L theta'^2) (theta' >= 1 n)."""
    rate = max(abs(spin_nmean), 1.0)
    return (4.0 / math.pi) * accel_out_nd / (4.0 * length_nd * rate * rate)


def reel_days(start_m: np.ndarray, goal_m: np.ndarray, max_rate_m_s: float,
              servo_days: float, tol_m: np.ndarray) -> float:
    """Days to reel every tether to its goal: the distance at the rate limit, plus the
    servo's exponential approach to within the tolerance."""
    dist = np.abs(goal_m - start_m)
    at_rate = dist / max_rate_m_s / units.SECONDS_PER_DAY
    settle = servo_days * np.log(np.maximum(dist / tol_m, 1.0))
    return float(np.max(at_rate + settle))


def length_tolerance_m(goal_m, tol_m: float, tol_frac: float) -> np.ndarray:
    """The success criterion's length tolerance at goal lengths [m]."""
    return np.maximum(tol_m, tol_frac * np.asarray(goal_m, dtype=float))


def draw(rng: np.random.Generator, cfg, spin_nmean: float, g_factor: float) -> Goal:
    """A start and a goal for an episode whose start spin is ``spin_nmean`` (module doc).

    ``g_factor``: the time mean of (U_xx - U_yy)/12 along the reference
    (:func:`physics.pumping.orbit_g_factor`; 1 at the L2 point).
    """
    g = cfg.goal
    act = cfg.actuators
    n = cfg.n_tethers
    lo, hi = g.goal_length_range_m
    big_f = g.goal_max_length_factor
    ratio = g.goal_max_length_ratio
    s_lo, s_hi = g.goal_spin_range_nmean
    fr_lo, fr_hi = g.goal_momentum_fraction_range
    omega0 = spin_nmean + 1.0
    accel_out = units.m_s2_to_nd(act.max_reel_accel_m_s2)
    succ = cfg.success
    horizon = cfg.task.horizon_days
    for _ in range(MAX_DRAWS):
        mean0 = lo * (hi / lo) ** rng.uniform()
        start = mean0 * ratio ** rng.uniform(-0.5, 0.5, n)
        f = big_f ** rng.uniform(-1.0, 1.0)
        goal = mean0 * f * ratio ** rng.uniform(-0.5, 0.5, n)
        pump_days = g.goal_max_pump_days * rng.uniform()
        frac = rng.uniform(fr_lo, fr_hi)
        # drawn again, not clipped (a clip would heap goals on the edges)
        if (start.min() < lo or start.max() > hi or goal.min() < lo or goal.max() > hi
                or np.any(goal > big_f * start) or np.any(goal * big_f < start)):
            continue
        l0 = units.m_to_nd(start)
        lg = units.m_to_nd(goal)
        h0 = float(np.mean(l0 ** 2)) * omega0
        l_pump2 = max(float(np.mean(l0 ** 2)), float(np.mean(lg ** 2)))
        omega_p = h0 / l_pump2
        depth = g.goal_pump_efficiency * min(
            act.spin_pump_depth, pump_depth_limit(math.sqrt(l_pump2), omega_p - 1.0, accel_out))
        dh = frac * pump_rate_nd(omega_p, g_factor, depth) * l_pump2 \
            * units.days_to_tau(pump_days)
        omega_goal = (h0 + dh) / float(np.mean(lg ** 2))
        spin_goal = omega_goal - 1.0
        if not s_lo <= spin_goal <= s_hi:
            continue
        tol = length_tolerance_m(goal, succ.length_tolerance_m, succ.length_tolerance_fraction)
        t_reel = reel_days(start, goal, act.max_reel_rate_m_s, act.reel_target_time_days, tol)
        budget = (t_reel + pump_days) * g.goal_budget_margin + g.goal_settle_days
        if budget > horizon:
            continue
        return Goal(start_m=start, lengths_m=goal, spin_nmean=float(spin_goal),
                    budget_days=float(budget), kind=kind_of(start, goal), pump_days=pump_days,
                    reel_days=t_reel)
    raise ValueError(f"no goal of the goal section's distribution is reachable from a start "
                     f"spin of {spin_nmean:g} n in {MAX_DRAWS} draws: widen goal."
                     "goal_spin_range_nmean or task.horizon_days, or narrow "
                     "randomization.spin_range_nmean")


#: reset options that set one episode's start and goal (:func:`from_options`)
GOAL_OPTIONS = ("start_lengths_m", "goal_lengths_m", "goal_spin_nmean", "goal_budget_days")


def check_options(options, cfg) -> None:
    """Validate the goal options of ``reset(options=...)`` (a ValueError names the key and its
    allowed range): ``goal_lengths_m`` (N lengths) and ``goal_spin_nmean`` set the goal,
    ``start_lengths_m`` (N) the start, ``goal_budget_days`` the budget (default: the
    distribution's rule, :func:`budget_days`); the first three go together."""
    if not isinstance(options, Mapping):
        return  # the randomisation's check names a malformed options argument
    keys = [k for k in GOAL_OPTIONS if k in options]
    if not keys:
        return
    if not cfg.goal.goal_enabled:
        raise ValueError(f"options {keys}: the scenario {cfg.name!r} is not goal-conditioned")
    missing = [k for k in GOAL_OPTIONS[:3] if k not in options]
    if missing:
        raise ValueError(f"options {keys} need {', '.join(missing)} as well (a goal is set "
                         "whole: start lengths, goal lengths and goal spin)")
    act = cfg.actuators
    n = cfg.n_tethers
    for key in ("start_lengths_m", "goal_lengths_m"):
        v = np.asarray(options[key], dtype=float)
        if v.shape != (n,) or not np.all(np.isfinite(v)) or np.any(v < act.min_tether_length_m) \
                or np.any(v > act.max_tether_length_m):
            raise ValueError(f"options[{key!r}] = {options[key]!r} is out of range: allowed {n} "
                             f"lengths in [{act.min_tether_length_m:g}, "
                             f"{act.max_tether_length_m:g}] m")
        ratio = act.governor_max_length_ratio
        if act.reel_governor and ratio is not None and v.max() >= ratio * v.min():
            raise ValueError(f"options[{key!r}] = {options[key]!r}: the longest tether must be "
                             f"below actuators.governor_max_length_ratio = {ratio:g} x the "
                             "shortest (the shield's spread limit)")
    spin = options["goal_spin_nmean"]
    if not (isinstance(spin, int | float) and math.isfinite(spin) and spin > -1.0):
        raise ValueError(f"options['goal_spin_nmean'] = {spin!r} is out of range: allowed a "
                         "number > -1 n (a positive inertial spin)")
    budget = options.get("goal_budget_days")
    if budget is not None and not (isinstance(budget, int | float)
                                   and 0.0 < budget <= cfg.task.horizon_days):
        raise ValueError(f"options['goal_budget_days'] = {budget!r} is out of range: allowed "
                         f"(0, {cfg.task.horizon_days:g}] days (task.horizon_days)")


def budget_days(cfg, start_m, goal_m, spin_nmean: float, goal_spin_nmean: float,
                g_factor: float) -> tuple[float, float, float]:
    """(budget, reeling time, pumping time) [days] of a goal by the distribution's rule: the
    pumping time is the angular momentum to add or remove over the pump's rate at the longer
    of the start and goal lengths (:func:`draw`'s model)."""
    g = cfg.goal
    act = cfg.actuators
    sc = cfg.success
    l0 = units.m_to_nd(np.asarray(start_m, dtype=float))
    lg = units.m_to_nd(np.asarray(goal_m, dtype=float))
    h0 = float(np.mean(l0 ** 2)) * (spin_nmean + 1.0)
    hg = float(np.mean(lg ** 2)) * (goal_spin_nmean + 1.0)
    l_pump2 = max(float(np.mean(l0 ** 2)), float(np.mean(lg ** 2)))
    omega_p = h0 / l_pump2
    depth = g.goal_pump_efficiency * min(act.spin_pump_depth, pump_depth_limit(
        math.sqrt(l_pump2), omega_p - 1.0, units.m_s2_to_nd(act.max_reel_accel_m_s2)))
    rate = pump_rate_nd(omega_p, g_factor, depth) * l_pump2
    pump = units.tau_to_days(abs(hg - h0) / rate) if rate > 0.0 else math.inf
    tol = length_tolerance_m(goal_m, sc.length_tolerance_m, sc.length_tolerance_fraction)
    reel = reel_days(np.asarray(start_m, float), np.asarray(goal_m, float),
                     act.max_reel_rate_m_s, act.reel_target_time_days, tol)
    return (reel + pump) * g.goal_budget_margin + g.goal_settle_days, reel, pump


def from_options(options, cfg, spin_nmean: float, g_factor: float) -> Goal:
    """The goal :func:`check_options` accepted."""
    start = np.asarray(options["start_lengths_m"], dtype=float)
    goal = np.asarray(options["goal_lengths_m"], dtype=float)
    spin = float(options["goal_spin_nmean"])
    budget, reel, pump = budget_days(cfg, start, goal, spin_nmean, spin, g_factor)
    if options.get("goal_budget_days") is not None:
        budget = float(options["goal_budget_days"])
    elif budget > cfg.task.horizon_days:
        raise ValueError(f"the goal needs a budget of {budget:.0f} days (reeling {reel:.0f}, "
                         f"pumping {pump:.0f}, x {cfg.goal.goal_budget_margin:g} + "
                         f"{cfg.goal.goal_settle_days:g}), beyond task.horizon_days = "
                         f"{cfg.task.horizon_days:g}: give options['goal_budget_days'] within "
                         "it, or a longer horizon_days")
    return Goal(start_m=start, lengths_m=goal, spin_nmean=spin, budget_days=budget,
                kind=kind_of(start, goal), pump_days=pump, reel_days=reel)


def kind_of(start_m: np.ndarray, goal_m: np.ndarray) -> str:
    """The goal's kind (:data:`GOAL_KINDS`) for the panel's breakdown: 'asymmetric' if the
    tethers' length changes differ by more than KIND_RATIO, else 'deploy' or 'retrieve' if the
    mean length moves by more than it, else 'spin change' (the spin the goal asks for then
    differs from the start's by what the pumping supplies)."""
    change = np.log(goal_m / start_m)
    if change.max() - change.min() > math.log(KIND_RATIO):
        return "asymmetric"
    f = float(np.mean(goal_m) / np.mean(start_m))
    if f > KIND_RATIO:
        return "deploy"
    if f < 1.0 / KIND_RATIO:
        return "retrieve"
    return "spin change"


# ------------------------------------------------------------------------------------------
# the goal reward, vectorised over leading axes
# ------------------------------------------------------------------------------------------
def _log_spin_error(ag, dg) -> np.ndarray:
    om = np.maximum(ag[..., -1] + 1.0, MIN_INERTIAL_SPIN)
    om_g = np.maximum(dg[..., -1] + 1.0, MIN_INERTIAL_SPIN)
    return np.abs(np.log(om / om_g))


def spin_within_tolerance(achieved_goal, desired_goal, cfg) -> np.ndarray:
    """Whether each achieved inertial spin is within the goal's relative band."""
    ag = np.asarray(achieved_goal, dtype=float)
    dg = np.asarray(desired_goal, dtype=float)
    return _log_spin_error(ag, dg) <= math.log1p(cfg.goal.goal_spin_tolerance)


def in_tolerance(achieved_goal, desired_goal, cfg) -> np.ndarray:
    """Whether each achieved goal is within the success tolerances of its desired goal: every
    length within max(length_tolerance_m, length_tolerance_fraction x goal) and the inertial
    spin within the relative band goal_spin_tolerance."""
    ag = np.asarray(achieved_goal, dtype=float)
    dg = np.asarray(desired_goal, dtype=float)
    sc = cfg.success
    tol = length_tolerance_m(dg[..., :-1], sc.length_tolerance_m, sc.length_tolerance_fraction)
    lengths_ok = np.all(np.abs(ag[..., :-1] - dg[..., :-1]) <= tol, axis=-1)
    return lengths_ok & spin_within_tolerance(ag, dg, cfg)


def badness(achieved_goal, desired_goal, cfg) -> np.ndarray:
    """In [0, 1): the mean of the lengths' and the spin's badness, each half linear in the
    logarithmic error up to the goal's largest factor (a gradient from anywhere) and half
    e / (e + tolerance) (steep within the tolerance), as the tasks' length badness."""
    ag = np.asarray(achieved_goal, dtype=float)
    dg = np.asarray(desired_goal, dtype=float)
    g = cfg.goal
    sc = cfg.success
    span = math.log(g.goal_max_length_factor)
    la = np.maximum(ag[..., :-1], 1e-3)
    ld = np.maximum(dg[..., :-1], 1e-3)
    err = np.abs(la - ld)
    tol = length_tolerance_m(ld, sc.length_tolerance_m, sc.length_tolerance_fraction)
    lengths = (0.5 * np.minimum(1.0, np.abs(np.log(la / ld)) / span)
               + 0.5 * err / (err + tol)).mean(axis=-1)
    es = _log_spin_error(ag, dg)
    ts = math.log1p(g.goal_spin_tolerance)
    spin = 0.5 * np.minimum(1.0, es / span) + 0.5 * es / (es + ts)
    return 0.5 * (lengths + spin)


def potential(achieved_goal, desired_goal, cfg) -> np.ndarray:
    """Phi = -goal_potential_budget x :func:`badness`."""
    return -cfg.goal.goal_potential_budget * badness(achieved_goal, desired_goal, cfg)


def goal_terms(achieved_goal, desired_goal, previous, held, at_end, budget_steps, cfg
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(potential, final, success) reward terms of transitions (module doc), vectorised."""
    g = cfg.goal
    reached = in_tolerance(achieved_goal, desired_goal, cfg) & np.asarray(held, dtype=bool)
    shaping = potential(achieved_goal, desired_goal, cfg) - potential(previous, desired_goal,
                                                                       cfg)
    final = np.where(reached, g.goal_reached_budget / np.maximum(budget_steps, 1), 0.0)
    success = np.where(reached & np.asarray(at_end, dtype=bool), g.goal_success_bonus, 0.0)
    return shaping, final, success


def _column(info, key: str) -> np.ndarray:
    """``info[key]`` of one info dict, a dict of arrays (a vector env's), or a sequence of
    dicts (HER's batch), as an array."""
    rows = [info] if isinstance(info, Mapping) else info
    for d in rows:
        if key not in d:
            raise ValueError(
                f"compute_reward: an info has no {key!r}; the reward needs the info the env "
                f"returned with each transition (the keys {', '.join(GOAL_INFO_KEYS)} and the "
                "reward terms), so give SB3's HerReplayBuffer "
                "replay_buffer_kwargs=dict(copy_info_dict=True) (its default passes empty "
                "infos)")
    if isinstance(info, Mapping):
        return np.asarray(info[key])
    return np.asarray([d[key] for d in info])


def compute_reward(achieved_goal, desired_goal, info: Any, cfg, reward_keys: Sequence[str]
                   ) -> np.ndarray | float:
    """The reward of transitions that reached ``achieved_goal`` while asked for
    ``desired_goal``, from the infos the env returned with them; equal to the env's reward
    for the goal it was given.  Leading axes broadcast (HER passes (B, N+1) goals and B infos);
    a single transition gives a float.  ``reward_keys``: the info keys of the reward terms in
    the env's order of summation (``core.REWARD_KEYS``)."""
    ag = np.asarray(achieved_goal, dtype=float)
    dg = np.asarray(desired_goal, dtype=float)
    single = ag.ndim == 1 and dg.ndim == 1
    if isinstance(info, Sequence | np.ndarray) and not isinstance(info, Mapping):
        info = list(np.asarray(info, dtype=object).reshape(-1))
    shape = np.broadcast_shapes(ag.shape[:-1], dg.shape[:-1])
    prev = _column(info, "previous_achieved_goal").astype(float)
    held = _column(info, "goal_constraints_held")
    at_end = _column(info, "goal_at_end")
    steps = _column(info, "goal_budget_steps").astype(float)
    shaping, final, success = goal_terms(ag, dg, prev, held, at_end, steps, cfg)
    # the env's order of summation: the terms in REWARD_KEYS order
    total = np.zeros(shape)
    for key in reward_keys:
        if key == "reward_potential":
            total = total + shaping
        elif key == "reward_final":
            total = total + final
        elif key == "reward_success":
            total = total + success
        else:
            total = total + _column(info, key).astype(float)
    return float(total) if single else total


# ------------------------------------------------------------------------------------------
# encodings
# ------------------------------------------------------------------------------------------
def flat_size(n_tethers: int) -> int:
    """Numbers the flat variant appends to the observation: 3 N + 3."""
    return 3 * n_tethers + 3


def encode_flat(achieved_goal, desired_goal, start_m, cfg) -> np.ndarray:
    """The goal part of the flat observation, each of order one: per tether ln(l*/l) / ln F
    (F = goal_max_length_factor); per tether ln(l*/l_0) / ln(span), the goal in the reel
    action's own units (l_0 the start, span actuators.reel_target_span: action a asks for
    l_0 span^a); per tether ln(l*/100 m); ln(h*/h) / ln 2, the angular momentum the pump must
    add (h = mean(l^2) (theta'+1), kept by reeling); ln(Omega*/Omega) / ln 2 (Omega =
    theta' + 1); asinh(theta'*/10 n)."""
    ag = np.asarray(achieved_goal, dtype=float)
    dg = np.asarray(desired_goal, dtype=float)
    l0 = np.maximum(np.asarray(start_m, dtype=float), 1e-3)
    span = math.log(cfg.goal.goal_max_length_factor)
    reel = math.log(cfg.actuators.reel_target_span)
    la = np.maximum(ag[..., :-1], 1e-3)
    ld = np.maximum(dg[..., :-1], 1e-3)
    om = np.maximum(ag[..., -1:] + 1.0, MIN_INERTIAL_SPIN)
    om_g = np.maximum(dg[..., -1:] + 1.0, MIN_INERTIAL_SPIN)
    h = np.mean(la ** 2, axis=-1, keepdims=True) * om
    h_g = np.mean(ld ** 2, axis=-1, keepdims=True) * om_g
    ln2 = math.log(2.0)
    return np.concatenate([np.log(ld / la) / span, np.log(ld / l0) / reel,
                           np.log(ld / FLAT_LENGTH_REF_M), np.log(h_g / h) / ln2,
                           np.log(om_g / om) / ln2, np.arcsinh(dg[..., -1:] / 10.0)],
                          axis=-1).astype(np.float32)


def flat_bound(cfg) -> float:
    """A bound no component of :func:`encode_flat` leaves within the length limits and
    spins below 1e4 n."""
    act = cfg.actuators
    span = math.log(cfg.goal.goal_max_length_factor)
    lr = math.log(max(act.max_tether_length_m, 1e-3) / 1e-3)
    return float(max(lr / span, lr / math.log(act.reel_target_span),
                     abs(math.log(1e-3 / FLAT_LENGTH_REF_M)),
                     (2.0 * lr + math.log(1e4 / MIN_INERTIAL_SPIN)) / math.log(2.0),
                     math.asinh(1e3)) + 1.0)
