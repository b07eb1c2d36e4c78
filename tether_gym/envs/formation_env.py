"""The scalar Gymnasium environment of a tethered formation on its halo orbit."""

from __future__ import annotations

import dataclasses
import os
from collections import deque
from collections.abc import Mapping
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tether_gym.physics import units

from . import core
from . import goal as goal_mod
from .config import ConfigError, ScenarioConfig, load_scenario

_ACTION_DTYPES = ("real numbers: float16/32/64 or integer arrays, or (nested) lists of numbers")
_REJECTED_KINDS = {
    "b": "bool is not a reel rate or a thrust; cast explicitly, e.g. a.astype(np.float32)",
    "c": "complex values would lose their imaginary part",
    "O": "object arrays are not numeric",
}


def observation_space(batch: core.FormationBatch) -> spaces.Space:
    """One formation's observation space: the Box of the observation, or with goal-conditioned
    scenarios Gymnasium's goal Dict (``observation``, ``achieved_goal``, ``desired_goal``;
    lengths [m] within [0, 2 max_tether_length_m], spin [n] within +-1e4) or its flat Box."""
    box = spaces.Box(batch.obs_low, batch.obs_high, dtype=np.float32)
    if not batch.goal_on:
        return box
    cfg = batch.cfg
    n = batch.n_tethers
    if cfg.goal.goal_observation == "flat":
        k = goal_mod.flat_size(n)
        bound = goal_mod.flat_bound(cfg)
        return spaces.Box(np.concatenate([batch.obs_low, np.full(k, -bound, np.float32)]),
                          np.concatenate([batch.obs_high, np.full(k, bound, np.float32)]),
                          dtype=np.float32)
    lmax = 2.0 * cfg.actuators.max_tether_length_m
    goal_box = spaces.Box(np.array([0.0] * n + [-1e4], np.float32),
                          np.array([lmax] * n + [1e4], np.float32), dtype=np.float32)
    return spaces.Dict({"observation": box, "achieved_goal": goal_box,
                        "desired_goal": goal_box})


def goal_reward_function(batch: core.FormationBatch):
    """The envs' ``compute_reward``: :func:`tether_gym.envs.goal.compute_reward` for the
    batch's scenario; an AttributeError (so that hasattr(), SB3's and Gymnasium's test of a
    goal env, sees none) on scenarios without a goal dict."""
    cfg = batch.cfg
    if not (batch.goal_on and cfg.goal.goal_observation == "dict"):
        raise AttributeError(f"compute_reward: the scenario {cfg.name!r} has no goal dict "
                             "(goal.goal_enabled false, or goal_observation 'flat')")

    def compute_reward(achieved_goal, desired_goal, info):
        return goal_mod.compute_reward(achieved_goal, desired_goal, info, cfg,
                                       core.REWARD_KEYS)

    return compute_reward


def validate_actions(action, shape: tuple[int, ...]) -> np.ndarray:
    """float64 copy of ``action`` with the expected shape; NaN or infinite entries raise.

    Bool, complex, object, string and other non-real dtypes raise ``ValueError`` (NumPy would
    turn bools into 0/1 and drop imaginary parts); so do bools inside a list of numbers.
    """
    try:
        a = np.asarray(action)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"action must be numeric with shape {shape}, got {action!r}") from exc
    kind = a.dtype.kind
    if kind not in "fiu":
        why = _REJECTED_KINDS.get(kind, "not a number")
        raise ValueError(f"action must be numeric: dtype {a.dtype} is not allowed ({why}); "
                         f"allowed {_ACTION_DTYPES}")
    if isinstance(action, list | tuple) and any(
            isinstance(v, bool | np.bool_) for v in np.asarray(action, dtype=object).flat):
        raise ValueError(f"action must be numeric: the list contains bools ({_REJECTED_KINDS['b']}"
                         f"); allowed {_ACTION_DTYPES}")
    a = np.asarray(a, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"action has shape {a.shape}, expected {shape} "
                         "(N reel rates, then the parent thrust x, y, z), each in [-1, 1]")
    if not np.isfinite(a).all():
        bad = ~np.isfinite(a)
        idx = [tuple(int(i) for i in ix) for ix in np.argwhere(bad)][:5]
        raise ValueError(f"action contains NaN or infinite entries at {idx}: actions must be "
                         "finite (values outside [-1, 1] are clipped, non-finite ones are not)")
    return a


def _sets_horizon_days(overrides: Mapping) -> bool:
    task = overrides.get("task")
    return "horizon_days" in overrides or (isinstance(task, Mapping) and "horizon_days" in task)


def resolve_config(scenario, config, max_episode_steps, overrides: Mapping) -> ScenarioConfig:
    """The env's config: ``load_scenario(scenario, config, **overrides)``, horizon set in steps.

    ``max_episode_steps = K`` sets ``task.horizon_days`` to K x ``control_interval_days`` (of
    the resolved config), so the env truncates itself after exactly K steps and the
    observation's horizon fraction counts down over them.  It applies on top of ``config`` like
    any keyword override.  Given with a ``horizon_days`` keyword, both must give the same number
    of steps, else ``ConfigError``.  ``None`` or ``-1`` (gymnasium's "no time limit") keep the
    configured horizon.
    """
    cfg = load_scenario(scenario, config, **overrides)
    k = max_episode_steps
    if k is None or (isinstance(k, int | np.integer) and not isinstance(k, bool) and k == -1):
        return cfg
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise ConfigError(f"max_episode_steps = {k!r} must be an integer >= 1 (control steps "
                          "per episode), or None / -1 to keep task.horizon_days")
    k = int(k)
    dt = cfg.task.control_interval_days
    if _sets_horizon_days(overrides):
        steps = core.horizon_steps(cfg.task)
        if steps != k:
            raise ConfigError(
                f"max_episode_steps = {k} conflicts with horizon_days = {cfg.task.horizon_days!r}"
                f" ({steps} steps of control_interval_days = {dt!r}): give one of them, or a "
                f"pair that agrees (horizon_days = {k * dt!r})")
        return cfg
    try:
        return cfg.replace(horizon_days=k * dt)
    except ConfigError as exc:
        raise ConfigError(f"max_episode_steps = {k} sets task.horizon_days = {k * dt!r} "
                          f"(x control_interval_days = {dt!r}), which is not allowed: {exc}"
                          ) from exc


def check_reset_options(batch: core.FormationBatch, options) -> None:
    """Validate one episode's reset ``options`` without drawing anything (call before seeding)."""
    try:
        goal_mod.check_options(options, batch.cfg)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    rz = batch.randomization_for(options)
    if isinstance(options, Mapping) and "goal_lengths_m" in options \
            and options.get("goal_budget_days") is None:
        # the budget rule at both ends of the start spin's range: a goal that fits the
        # horizon must fit it at every start spin the episode (or its autoresets) may draw
        f = batch.cfg.formation
        spins = rz.spin_range_nmean if rz.spin_range_nmean is not None else (f.spin_nmean,)
        for spin in spins:
            budget, reel, pump = goal_mod.budget_days(
                batch.cfg, options["start_lengths_m"], options["goal_lengths_m"], float(spin),
                float(options["goal_spin_nmean"]), batch._g_factor)
            if budget > batch.cfg.task.horizon_days:
                raise ConfigError(
                    f"options: the goal needs a budget of {budget:.0f} days from a start spin "
                    f"of {spin:g} n (reeling {reel:.0f}, pumping {pump:.0f}), beyond "
                    f"task.horizon_days = {batch.cfg.task.horizon_days:g}: give "
                    "options['goal_budget_days'] within it, or a longer horizon_days")
    mrr = rz.mass_ratio_range
    if options and "mass_ratio_range" in options and mrr is not None \
            and mrr[1] * batch.n_tethers >= 1.0:
        n = batch.n_tethers
        raise ConfigError(f"options['mass_ratio_range'] = {list(mrr)!r} is out of range: with "
                          f"N = {n} subsatellites allowed mu_i < 1/N = {1.0 / n:.4g} (the "
                          "parent keeps some mass)")


def spec_with_horizon(spec, steps: int):
    """``spec`` with ``max_episode_steps = steps`` (the env's own horizon; a copy if changed)."""
    if spec is None or spec.max_episode_steps == steps:
        return spec
    return dataclasses.replace(spec, max_episode_steps=int(steps))



class PhysicsSnapshot(NamedTuple):
    """:attr:`TetherFormationEnv.physics_state` (nondimensional, copies)."""

    y: np.ndarray  # (6 + 6N,) internal state (tether_gym.physics.eom's layout)
    length: np.ndarray  # (N,) tether lengths [eps*ell]
    rate: np.ndarray  # (N,) reel rates [eps*ell*n]
    reel_accel: np.ndarray  # (N,) reel accelerations flown over the last interval
    mass_ratios: np.ndarray  # (N,) mu_i
    time_tau: float  # since the reset

class TetherFormationEnv(gym.Env):
    r"""Reconfigure a spinning hub-and-spoke tethered formation while its parent flies a halo.

    ## Description

    A parent satellite and N subsatellites joined by massless, inextensible, taut tethers of
    variable length fly near the Sun–Earth L2 point in Hill's restricted three-body problem
    (Zhao & Cai's model, corrected; see ``docs/physics.md``).  The parent's centre of mass
    starts on a large periodic halo orbit (a corrected Table 1 row, the Genesis halos of Fig.
    8a, any A_z of a family) or at the static equilibrium near L2.  The agent drives the tether
    reels and a small thruster on the parent so that the formation keeps its spin and its
    planar, evenly spaced configuration, follows the scenario's length schedule (station-
    keeping, deployment, retrieval) and stays on the halo.  Between actions the full
    nonlinear equations are integrated with an adaptive DOP853 (``rtol`` 1e-10 by default).

    Registered scenarios (``configs/scenarios/*.yaml``): ``TetherGym/HaloStationkeeping-v1``,
    ``TetherGym/HaloDeployment-v1``, ``TetherGym/HaloRetrieval-v1``,
    ``TetherGym/L2StaticReconfiguration-v1``, ``TetherGym/HaloStationkeepingSRP-v1`` and
    ``TetherGym/Formation-v1`` (anything, from a config file or keywords).

    ## Action Space

    ``Box(-1, 1, (N + 3,), float32)``; values outside are clipped, NaN or inf raise.

    | Num      | Action                                     | Min | Max | Unit (at +-1)           |
    |----------|--------------------------------------------|-----|-----|-------------------------|
    | 0..N-1   | commanded reel rate l_i' of tether i       | -1  | 1   | ``max_reel_rate_m_s``  |
    | N..N+2   | parent thrust along x, y, z (rotating S_L) | -1  | 1   | ``max_thrust_newton``  |

    With ``actuators.spin_pump_command: action`` (the goal-conditioned tasks) the action has
    one more component, N+3, the spin pump's depth and sign.

    The thrust vector is clipped to the unit ball (|F| <= ``max_thrust_newton``).  Reel actuator:
    over each control interval (``control_interval_days``) a reel's rate ramps linearly toward
    its command, l'' = clip((command - l')/dt, -``max_reel_inward_accel_m_s2``,
    ``max_reel_accel_m_s2``) (outward acceleration unloads a tether, so its bound is set by the
    tension; inward, the reel's hardware sets it), so l and l' are continuous and l'' is
    bounded and constant within the interval; the command is first limited so that the length
    stays in [``min_tether_length_m``, ``max_tether_length_m``] (end of interval and braking
    curves; a reel-in is braked within the tension).  With ``reel_governor`` (on in every v1
    task) an interval whose tension fell below ``governor_min_tension_newton`` at any integrator
    step is flown again with less outward acceleration on that tether, down to the inward
    limit (docs/environments.md); with ``governor_max_length_ratio`` (1.5 in the halo tasks)
    it also refuses a payout on a tether already that many times longer than the shortest and
    a reel-in on one that many times shorter than the longest; with
    ``governor_reel_in_pace`` (0.5 on L2StaticReconfiguration) a reel-in speeds up by at most
    that many times the tension-safe outward acceleration, and its braking curve assumes the
    static tension's mean over the path to the floor; ``info["reel_accel_m_s2"]`` is
    what was flown.  The thrust
    is held constant over the interval (in the rotating frame).

    ## Observation Space

    ``Box(low, high, (10 + 10 N,), float32)``, each component of order one; ``low``/``high``
    are bounds no state can reach (``core.observation_bounds``).  Tether block i starts at
    index 9 + 10 i (layout and codec: ``tether_gym.envs.observation``).  Goal-conditioned
    scenarios (``goal.goal_enabled``) return Gymnasium's goal dict instead, ``observation``
    (this Box, its last number the share of the goal's budget left), ``achieved_goal`` and
    ``desired_goal`` ((l_1, ..., l_N, theta') in m and n), and have :attr:`compute_reward`;
    or, with ``goal_observation: flat``, this Box followed by the goal's encoding
    (``tether_gym.envs.goal.encode_flat``).

    | Index    | Observation                                     | Scaling                    |
    |----------|-------------------------------------------------|----------------------------|
    | 0..2     | parent position - reference at this phase [km]  | asinh(d/1 km)/asinh(D/1 km) |
    | 3..5     | parent velocity - reference [m/s]               | asinh(v/1e-4)/asinh(1e4)   |
    | 6, 7     | sin, cos of the halo phase 2 pi (t - t_0)/T     | (0, 1) at the L2 point     |
    | 8        | unstable-mode coordinate c [km] (below)         | asinh(c/1 km)/asinh(D/1 km) |
    | +0, +1   | sin theta_i, cos theta_i (in-plane angle, Eq. 1) |                           |
    | +2       | spacing theta_{i+1} - theta_i - 2 pi/N, wrapped | / pi                       |
    | +3       | phi_i - 90 deg (out-of-plane angle)             | / 90 deg                   |
    | +4, +5   | theta_i', phi_i' [n]                            | asinh(rate/S)              |
    | +6       | l_i - target (next waypoint) [m]                | asinh(e/1 m)/asinh(L_i/1 m) |
    | +7       | l_i - scheduled length now [m]                  | asinh(e/1 m)/asinh(L_i/1 m) |
    | +8       | l_i' [m/s]                                      | / ``max_reel_rate_m_s``    |
    | +9       | tension T_i (per m_i)                           | asinh(T/T_ref)             |
    | 9 + 10 N | fraction of the horizon left                    | 1 -> 0                     |

    D = ``max_halo_deviation_km``; S = the largest spin of the scenario (>= 1 n); L_i = the
    largest leg of the schedule (>= 10 % of the longest length); T_ref = l_max ((S+1)^2 + 8)
    n^2, the tension of a tether along x in Hill's field (U_xx = 9 at L2).  c = w(t) .
    (centre of mass - reference) is the formation's deviation along the reference's unstable
    Floquet mode (the left eigenvector of the monodromy matrix carried along the orbit; at the
    L2 point the saddle's),
    scaled to x-equivalent km: the part of the deviation that grows on its own (x e every
    24.5 d on the Genesis halo) and that a station-keeping thrust must hold near zero
    (``tether_gym.physics.halo.UnstableMode``); also ``info["halo_unstable_mode_km"]``.

    ## Rewards

    A success bonus, and bounded shaping that can never outweigh it
    (:class:`~tether_gym.envs.config.RewardConfig`; each weight and budget is a typed keyword
    argument of the env). ``reward = spin + plane + config + halo + length + effort + alive +
    potential + final + termination + success``, each term in ``info["reward_<term>"]``, with
    H the horizon in steps, u = ``quality_budget``/H and W the sum of the relative weights:

    - alive = +u on every step that does not terminate; the next six terms subtract from it
      u w_k bad_k / W, each badness bad_k in [0, 1], so a step's quality lies in [0, u]:
    - spin: w_spin clip((Omega* - mean theta')/Omega*, 0, 1) + w_floor clip((2 Omega_f -
      min theta')/Omega_f, 0, 1): shortfall below ``target_spin_nmean`` (spinning faster is not
      penalised) and a barrier as the slowest tether nears ``spin_floor_nmean``;
    - plane: w_plane mean_i min(1, ((phi_i - 90 deg)/``plane_scale_deg``)^2);
    - config: w_config mean_i min(1, (spacing error_i/``spacing_scale_deg``)^2);
    - halo: w_halo h, h = d/(d + ``halo_scale_km``)/2 + |c|/(|c| + ``halo_mode_scale_km``)/2,
      d the parent's distance [km] from the reference and c its unstable-mode coordinate [km]
      (the distance term alone says nothing until the orbit is already lost: a 0.5 km error
      along the mode can no longer be caught with 1e-7 N, and reaches 100 km 130 days later);
    - length: w_length mean_i g(|l_i - l_sched,i(t)|), the schedule badness g(e) = min(1,
      e/L_i)/2 + e/(e + ``length_scale_m``)/2 (linear over the tether's largest leg L_i, and
      steep within the success tolerance, about ``length_scale_m``);
    - effort: w_thrust |F|/F_max + w_reel mean_i min(1, |T_i l_i'|/(T_ref l'_max)) + w_limit
      mean_i min(1, |c_i - c'_i|/l'_max), c_i the commanded rate and c'_i what the length
      limits, the braking curve and the spread limit left of it (``reel_limit_weight``, 0 in
      every shipped task: a training setting, since at a length floor every further reel-in
      command flies the same and nothing else in the return says so);
    - potential = Phi(s') - Phi(s), Phi = -``potential_budget`` (mean_i g(|l_i -
      l_sched,i|)/2 + h/2): potential-based shaping
      toward the schedule and the halo, gamma = 1 (it telescopes to Phi(s_T) - Phi(s_0));
      with ``momentum_weight`` w > 0, Phi = -``potential_budget`` (mean_i g/2 + h/2 + w m)/(1
      + w), m in [0, 1] the share of the angular momentum l_f^2 (s_min + 1) per unit mass the
      final spin criterion needs that the formation lacks (``RewardConfig.momentum_weight``);
    - final = ``final_length_budget`` (1 - mean_i g(|l_i - l_final,i|)) on the step that
      reaches the horizon;
    - waypoint (in the final term) = ``waypoint_budget``/K (1 - mean_i g(|l_i - l_k,i|)) on
      the first control step at or after each of the K intermediate waypoints l_k (0 in
      every task: a training setting);
    - termination = -``termination_penalty`` on a terminating step (no quality is paid there);
    - success = ``success_bonus`` on the last step of a successful episode
      (``info["is_success"]``).

    Per episode: quality in [0, ``quality_budget``], potential in [-``potential_budget``,
    ``potential_budget``], final in [0, ``final_length_budget`` + ``waypoint_budget``]. With
    the defaults (bonus 10,
    budgets 0.5, 0.1, 0.1, penalty 0.1) a successful episode returns at least 9.9 and a failed
    one at most 0.7, and two policies whose success rates differ by 10 points or more always
    rank by success (``RewardConfig.rank_margin`` > 0); ending early never pays.

    The success criterion (the ``success`` section, :class:`~tether_gym.envs.config.
    SuccessConfig`) is checked in the kernel: the horizon reached; every final length, and
    every length at an intermediate waypoint (at the first control step at or after it),
    within max(``length_tolerance_m``, ``length_tolerance_fraction`` x target); max |phi -
    90 deg| and max spacing error over every integrator step within their bounds; the mean
    spin at the end >= ``min_final_spin_nmean`` if the task asks for spin; the parent within
    ``halo_tolerance_km`` of the reference. The last step's ``info["success_failures"]``
    names what failed.

    ## Starting State

    The formation's centre of mass is placed on the reference at ``start_phase`` plus an
    injection error drawn uniformly within +-``injection_position_km`` and
    +-``injection_velocity_m_s`` per axis; the tether angles and rates are the scenario's
    (``theta_deg``, ``phi_deg``, ``spin_nmean``, ``phi_rate_nmean``) plus uniform perturbations; the
    spin and the mass ratio may be drawn from ``spin_range_nmean`` and ``mass_ratio_range``;
    reels start at the initial lengths at rest.  ``reset(options={...})`` overrides any
    ``randomization`` key for one episode (a single number fixes a range).

    ## Episode End

    ``terminated`` (with ``info["termination_reason"]``): ``"slack_tether"`` (a tension at or
    below ``slack_tension_newton`` at any integrator step of the interval),
    ``"subsatellite_collision"``
    (two subsatellites closer than ``min_separation_m`` at any integrator step),
    ``"halo_deviation"`` (parent farther than ``max_halo_deviation_km`` from the reference) or
    ``"numerical_failure"`` (the integrator failed; the last good state is returned).
    ``truncated`` after ``horizon_days`` (the env truncates itself: no ``TimeLimit`` wrapper,
    so a changed horizon takes effect; the observation carries the fraction left).  The horizon
    in steps is ``env.unwrapped.horizon_steps``, and ``spec.max_episode_steps`` states it.

    ``info`` carries the reward terms and the mission metrics in SI: ``halo_deviation_km``,
    ``min_tension_newton`` (over the interval), ``max_phi_deviation_deg``,
    ``max_spacing_error_deg``, ``spin_nmean``, ``delta_v_m_s`` (parent, cumulative),
    ``thrust_newton``,
    ``min_separation_m``, their ``episode_*`` extremes, ``time_days`` and per-tether arrays
    ``tether_length_m``, ``tether_rate_m_s``, ``tension_newton``, ``tether_spin_nmean``,
    ``phi_deviation_deg``, ``spacing_error_deg``, ``scheduled_length_m``.

    ## Arguments

    ```python
    import gymnasium as gym
    import tether_gym  # registers the ids
    env = gym.make("TetherGym/HaloDeployment-v1", spin_weight=2.0, horizon_days=100)
    env = gym.make("TetherGym/Formation-v1", config="my_scenario.yaml")
    envs = gym.make_vec("TetherGym/HaloRetrieval-v1", num_envs=16,
                        vectorization_mode="vector_entry_point")
    ```

    - ``scenario``: a shipped scenario name or a YAML path (set by the registered ids);
    - ``config``: a YAML path, dict or :class:`~tether_gym.envs.config.ScenarioConfig`
      applied on top;
    - ``render_mode``: ``None`` or ``"rgb_array"`` (the formation in its spin plane with an
      orbit inset; ``RecordVideo`` works with it);
    - ``max_episode_steps``: the horizon in control steps, K (sets ``horizon_days`` to K x
      ``control_interval_days``; with a ``horizon_days`` keyword, both must agree).  The
      vector env takes it too, so ``gym.make_vec(id, B, max_episode_steps=K)`` reaches it in
      the default and ``"vector_entry_point"`` modes.  ``gym.make(id, max_episode_steps=K)``
      and make_vec's ``"sync"``/``"async"`` modes do not pass it to the env: gymnasium
      consumes it and adds its ``TimeLimit`` wrapper, a maximum, so episodes end at
      min(K, horizon) and the observation counts down to the env's own horizon; pass
      ``horizon_days`` there to move the horizon itself;
    - ``**overrides``: any leaf key of the config (``horizon_days=30``, ``spin_weight=2.0``,
      ``max_thrust_newton=2e-7``) or a section dict (``reward={...}``); validated, with an error
      naming the key, the value and the allowed range.

    ## Version History

    - v2 (in progress, registered as ``TetherGymPreview/<Task>-v2``, or ``scenario="<task>_v2"``):
      the same tasks with actions an exploring agent cannot steer by themselves, in the env: each
      reel action asks for a length relative to the task's schedule (``actuators.reel_command:
      schedule``: the scheduled length x (1 + (span - 1) a), or x span^a on the deployment;
      approached with a 15-day time constant, 13.5 days at L2, where the turnaround then has a
      margin; the target a stop); on the deployment the env pumps the spin and damps the pair's
      spacing itself and the action sets the mean length (``actuators.spin_pump``, the classical
      controller's pumping and damper); the env holds the halo with its own periodic LQR on the
      centre of mass (``actuators.thrust_command: hold``, the classical controller's gains) and
      ignores the thrust action (``thrust_residual_share: 0``); that thrust is fired along the
      tether line only (``actuators.thrust_frame: tether_line``); every governor paces its reel-ins
      (``governor_reel_in_pace``: 0.4 on the station-keeping, where saturated actions flipped every
      step then do not drift the length, 0.5 on the other halo tasks, 1.25 at L2), and on the
      station-keeping the shield also damps the pair's spacing (``governor_spacing_gain``: held
      saturated reels desynchronised the pair until a tether slackened).  The success
      criterion and the observation are v1's, and so is the reward but on L2StaticReconfiguration
      (v2 prices the schedule and the turnaround) and HaloDeployment (v2 prices the schedule and, in
      its potential, the angular momentum the final spin still needs, ``reward.momentum_weight``):
      ``reward`` in their scenario files.  The classical controller wins the four tasks' v2 (and
      95 % of the SRP variant), and the zero action wins HaloStationkeeping v2 (its only
      v1 difficulty was the halo); ``configs/train/ppo_v2.yaml`` trains them.  HaloRetrieval
      v2 integrates at ``physics.rtol`` 1e-8 (``atol`` 1e-11) instead of 1e-10: it spins up
      100x, so its steps cost the most, and what its success criterion reads moves by under
      1 % of each tolerance from an integration at 1e-12.  Every step's info, on
      every version, carries ``cost`` and its terms (``cost_tension``, ``cost_separation``,
      ``cost_halo``).
    - v1: a return that ranks by success (success bonus, bounded per-step quality,
      potential-based shaping, a final-length term; ``is_success`` and ``success_failures`` in
      the last info, from the ``success`` section); an asymmetric reel bound (outward by the
      tension, ``max_reel_inward_accel_m_s2`` inward) and a tension governor
      (``reel_governor``, ``governor_min_tension_newton``, and a length-spread limit
      ``governor_max_length_ratio``, added in v1's last revision: it removed the bang-bang
      slack of the halo tasks; the controllers' and residuals' panel rows are unchanged, the
      from-scratch retrieval agent went from 22 to 28 %); max/min metrics, collision and
      slack checks over every integrator step; a 45 m floor on HaloRetrieval (bounded step cost);
      HaloStationkeeping's injection box within the recoverable set (+-0.3 km, +-3e-5 m/s);
      a tension-governed payout on L2StaticReconfiguration (its round trip becomes
      feasible); ``max_episode_steps`` sets the horizon; info adds ``reel_accel_m_s2``,
      ``governor_engaged`` and ``episode_min_separation_m``; the observation (10 + 10 N)
      and the halo terms of the reward include the unstable-mode coordinate c
      (``halo_mode_scale_km``, ``info["halo_unstable_mode_km"]``), the length errors in
      the observation are asinh-scaled (1 m resolved on every leg) and the length terms of
      the reward never saturate (added before v1 was
      released, in the session that started the from-scratch agents).  Later, with no
      change to any task's numbers: the reward key ``reel_limit_weight`` (default 0, a
      training setting), and later ``waypoint_budget`` (default 0, a training setting).
      v1's last revision: L2StaticReconfiguration's governor paces its reel-ins
      (``governor_reel_in_pace: 0.5``; random and bang-bang reels slackened 43-44 % of its
      episodes, none now; the classical controller's row stays at 100 %); the halo tasks
      are unchanged.  v0 is no longer registered.
    - v0: initial release (corrected equations, reel actuator with bounded acceleration,
      parent thrust, CoM injection on the reference halo).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 15}
    _spec = None

    def __init__(self, scenario: str | os.PathLike | None = None,
                 config: str | os.PathLike | Mapping | ScenarioConfig | None = None,
                 render_mode: str | None = None, max_episode_steps: int | None = None,
                 **overrides: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} is not supported: allowed None or "
                             f"{self.metadata['render_modes']}")
        self.config = resolve_config(scenario, config, max_episode_steps, overrides)
        self.render_mode = render_mode
        self._batch = core.FormationBatch(self.config, 1, parallel=False)
        n = self.config.n_tethers
        self.n_tethers = n
        a = self._batch.action_size
        self.action_space = spaces.Box(-1.0, 1.0, (a,), np.float32)
        self.observation_space = observation_space(self._batch)
        self._action_shape = (a,)
        self._actions = np.zeros((1, a))
        self._done_reason: str | None = None
        self._trail: deque = deque(maxlen=200)
        self._reset_called = False

    @property
    def horizon_steps(self) -> int:
        """Control steps per episode (the env truncates itself after them)."""
        return self._batch.horizon_steps

    @property
    def spec(self):
        return self._spec

    @spec.setter
    def spec(self, value):
        # gymnasium.make sets max_episode_steps=None (no TimeLimit); state the env's own horizon
        self._spec = spec_with_horizon(value, self.horizon_steps)

    # ---------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        check_reset_options(self._batch, options)  # before seeding: bad options change nothing
        super().reset(seed=seed)
        self._batch.reset_member(0, self.np_random, options)
        self._done_reason = None
        self._reset_called = True
        self._trail.clear()
        if self.render_mode is not None:
            self._trail.append(self.parent_position_km)
        return self._observation(), self._batch.info(0)

    def step(self, action):
        if not self._reset_called:
            raise RuntimeError("call reset() before step()")
        if self._done_reason is not None:
            raise RuntimeError(f"the episode has ended ({self._done_reason}); call reset()")
        self._actions[0] = validate_actions(action, self._action_shape)
        batch = self._batch
        batch.step(self._actions)
        info = batch.info(0)
        reward = 0.0
        for key in core.REWARD_KEYS:  # the same sum, in the same order, as the info terms
            reward += info[key]
        terminated = bool(batch.reason[0] != core.REASON_NONE)
        truncated = bool(batch.truncated[0]) and not terminated
        if terminated:
            self._done_reason = info["termination_reason"]
        elif truncated:
            self._done_reason = "truncated at the horizon"
        if self.render_mode is not None:
            self._trail.append(self.parent_position_km)
        return self._observation(), reward, terminated, truncated, info

    def _observation(self):
        b = self._batch
        if not b.goal_on:
            return b.obs[0].copy()
        o = b.goal_observation(np.array([0]), self.config.goal.goal_observation == "flat")
        return o[0] if isinstance(o, np.ndarray) else {k: v[0] for k, v in o.items()}

    @property
    def compute_reward(self):
        """Goal-conditioned scenarios: the reward of transitions that reached
        ``achieved_goal`` while asked for ``desired_goal``, from the info the env returned
        with each (Gymnasium-Robotics' convention, vectorised over leading axes: HER's
        ``HerReplayBuffer`` relabels goals with it); equal to the env's reward for the goal
        it was given (:func:`tether_gym.envs.goal.compute_reward`)."""
        return goal_reward_function(self._batch)

    # ---------------------------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """Copy of the internal physics state y (eom's layout, S_L units)."""
        return self._batch.y[0].copy()

    @property
    def physics_state(self) -> PhysicsSnapshot:
        """Copies of everything the physics core needs to re-integrate the next interval
        (nondimensional, :mod:`tether_gym.physics.units`): the state y, the tether lengths,
        rates and the reel accelerations of the last interval, the mass ratios and the time."""
        s = self._batch.state
        return PhysicsSnapshot(y=s.y[0].copy(), length=s.l[0].copy(), rate=s.ld[0].copy(),
                               reel_accel=s.ldd[0].copy(), mass_ratios=s.mu[0].copy(),
                               time_tau=float(s.steps[0] * self._batch.dt))

    @property
    def observation_scales(self):
        """The scales the observation is encoded with (:class:`tether_gym.envs.observation.
        ObsScales`, nondimensional): length-error scales per tether, the tension reference,
        ..."""
        return self._batch.obs_scales

    @property
    def reference_halo(self):
        """The reference orbit the parent flies (a :class:`~tether_gym.physics.halo.
        ReferenceHalo`; ``track_km()`` samples it in km); the L2 point for a static task."""
        return self._batch.reference

    @property
    def mass_ratios(self) -> np.ndarray:
        """(N,) this episode's subsatellite mass ratios mu_i = m_i / total mass."""
        return self._batch.state.mu[0].copy()

    @property
    def elapsed_steps(self) -> int:
        """Control steps since the last reset."""
        return int(self._batch.steps[0])

    @property
    def tether_length_m(self) -> np.ndarray:
        return units.nd_to_m(self._batch.l[0])

    @property
    def tether_rate_m_s(self) -> np.ndarray:
        return units.nd_to_m_s(self._batch.ld[0])

    @property
    def time_days(self) -> float:
        return float(units.tau_to_days(self._batch.steps[0] * self._batch.dt))

    @property
    def parent_position_km(self) -> np.ndarray:
        return self._batch.y[0, :3] * units.LENGTH_UNIT_M / 1000.0

    def reel_action(self, rate_m_s) -> np.ndarray:
        """Action components (before clipping) commanding reel rates ``rate_m_s`` [m/s]."""
        return self._batch.reel_action(rate_m_s)

    def thrust_action(self, force_newton) -> np.ndarray:
        """Action components commanding a parent thrust ``force_newton`` [N] (x, y, z)."""
        return self._batch.thrust_action(force_newton)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; "
                            "use gym.make(..., render_mode='rgb_array')")
            return None
        from .render import render_frame

        n = self.n_tethers
        y = self._batch.y[0]
        u = y[6:].reshape(n, 6)[:, :3]
        vectors = u * self.tether_length_m[:, None]
        taut = self._batch.tens[0] > 0.0
        return render_frame(vectors, taut, self._batch.reference.track_km(256),
                            self.parent_position_km, np.array(self._trail),
                            text_lines=(f"day {self.time_days:.0f}",))
