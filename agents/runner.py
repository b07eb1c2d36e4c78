"""Run policies on held-out seeds of a scenario and collect each episode's metrics.

All episodes of a policy run at once on the native vector env
(:class:`~tether_gym.envs.vector_env.TetherFormationVectorEnv`, one episode per sub-env,
autoreset disabled), sub-env i reset with seed ``seed + i``: the same episodes, bit for bit,
as a scalar env reset with ``seed + i`` (:func:`run_scalar_episode`, the reference; training
uses small seeds; the default here is 10,000).  Each episode's metrics are read from the info
of its last step; rows that have ended are frozen by the vector env
(``AutoresetMode.DISABLED``) until every row has ended.

**Success is the env's.**  An episode succeeds when its last step's ``info["is_success"]`` is
true; ``info["success_failures"]`` names the failed conditions.  The env computes both from
the scenario's ``success`` section (:class:`~tether_gym.envs.config.SuccessConfig`); this
module only reads them.

:func:`evaluate` runs several policies (objects, or specs of
:func:`~tether_gym.agents.policies.make_policy`) on one scenario and returns an
:class:`~tether_gym.agents.results.EvaluationResult`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from tether_gym.agents.base import SupportsPredict, resolve_scenario
from tether_gym.agents.policies import make_policy
from tether_gym.agents.results import EpisodeResult, EvaluationResult, PolicyEvaluation
from tether_gym.agents.simple import seed_policy_episodes
from tether_gym.envs.config import ScenarioConfig
from tether_gym.envs.formation_env import TetherFormationEnv
from tether_gym.envs.vector_env import TetherFormationVectorEnv

__all__ = ["DEFAULT_SEED", "evaluate", "run_policy_batch", "run_scalar_episode"]

#: The first held-out seed (training uses small seeds).
DEFAULT_SEED = 10_000


def _split_failures(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in str(text).split(",") if s.strip())


def _episode_result(get: Callable[[str], Any], cfg: ScenarioConfig, seed: int, ret: float,
                    steps: int, terminated: bool, governed: int,
                    waypoint_lengths: np.ndarray | None = None) -> EpisodeResult:
    """Build the result from ``get(info key)`` (the episode's last info), the governed steps
    and the lengths at the intermediate waypoints (K, N) (:class:`_WaypointProbe`)."""
    lengths = np.asarray(get("tether_length_m"), dtype=float)
    sched = np.asarray(get("scheduled_length_m"), dtype=float)
    final_wp = np.asarray(cfg.task.length_schedule[-1][1], dtype=float)
    kind = ""
    if cfg.goal.goal_enabled:  # the goal is the schedule's end and the target
        sched = final_wp = np.asarray(get("goal_lengths_m"), dtype=float)
        kind = str(get("goal_kind"))
    return EpisodeResult(
        seed=int(seed), episode_return=float(ret), steps=int(steps),
        end_reason=str(get("termination_reason")) if terminated else "truncated",
        time_days=float(get("time_days")),
        final_length_error_m=float(np.abs(lengths - sched).max()),
        final_target_error_m=float(np.abs(lengths - final_wp).max()),
        final_tether_length_m=tuple(float(x) for x in lengths),
        min_tension_newton=float(get("episode_min_tension_newton")),
        max_phi_deviation_deg=float(get("episode_max_phi_deviation_deg")),
        max_spacing_error_deg=float(get("episode_max_spacing_error_deg")),
        max_halo_deviation_km=float(get("episode_max_halo_deviation_km")),
        delta_v_m_s=float(get("delta_v_m_s")),
        final_spin_nmean=float(get("spin_nmean")),
        waypoint_lengths_m=() if waypoint_lengths is None else tuple(
            tuple(float(x) for x in row) for row in waypoint_lengths
            if not np.isnan(row).any()),  # reached in time order: a prefix
        success=bool(get("is_success")),
        failures=_split_failures(get("success_failures")),
        min_separation_m=float(get("episode_min_separation_m")),
        governed_steps=int(governed), goal_kind=kind,
    )


class _WaypointProbe:
    """The lengths of B episodes at the intermediate waypoints of the schedule: for each, at
    the first control step whose time is at or after the waypoint's."""

    def __init__(self, cfg: ScenarioConfig, num: int):
        sched = cfg.task.length_schedule
        self.times = np.array([float(t) for t, _ in sched[1:-1]])
        self.lengths = np.full((num, len(self.times), cfg.n_tethers), np.nan)

    def update(self, time_days, lengths_m, live) -> None:
        """Record, for the rows ``live``, the waypoints passed by ``time_days`` (B,)."""
        if not self.times.size:
            return
        t = np.asarray(time_days, dtype=float).reshape(-1, 1)
        new = ((t >= self.times[None, :] - 1e-9) & np.isnan(self.lengths[..., 0])
               & np.asarray(live, dtype=bool).reshape(-1, 1))
        rows, ks = np.nonzero(new)
        self.lengths[rows, ks] = np.asarray(lengths_m, dtype=float).reshape(
            len(t), -1)[rows]


def _row(info: Mapping[str, Any], i: int) -> Callable[[str], Any]:
    """``get(key)`` of sub-env i's entry in a vector env's info."""
    return lambda key: info[key][i]



def run_policy_batch(policy: SupportsPredict, venv: TetherFormationVectorEnv, seed: int,
                     options: Mapping[str, Any] | None = None, *, name: str = "policy"
                     ) -> PolicyEvaluation:
    """One episode per sub-env of ``venv`` (autoreset disabled), sub-env i seeded seed + i."""
    if venv.autoreset_mode != AutoresetMode.DISABLED:
        raise ValueError("run_policy_batch needs a vector env with AutoresetMode.DISABLED")
    t0 = time.perf_counter()
    cfg = venv.config
    b = venv.num_envs
    opts = dict(options or {})
    obs, _ = venv.reset(seed=seed, options=opts or None)
    seed_policy_episodes(policy, range(seed, seed + b))
    recorded = np.zeros(b, dtype=bool)
    returns = np.zeros(b)
    steps = np.zeros(b, dtype=np.int64)
    governed = np.zeros(b, dtype=np.int64)
    results: list[EpisodeResult | None] = [None] * b
    state = None
    episode_start = np.ones(b, dtype=bool)
    probe = _WaypointProbe(cfg, b)
    while not recorded.all():
        actions, state = policy.predict(obs, state=state, episode_start=episode_start,
                                        deterministic=True)
        actions = np.array(actions, dtype=np.float64).reshape(b, -1)
        # rows already recorded are frozen by the vector env (AutoresetMode.DISABLED)
        obs, rewards, terminated, truncated, info = venv.step(actions)
        live = ~recorded
        returns[live] += rewards[live]
        steps[live] += 1
        governed[live] += np.asarray(info["governor_engaged"])[live] > 0.5
        ended = terminated | truncated
        probe.update(info["time_days"], info["tether_length_m"], live)
        for i in np.flatnonzero(ended & live):
            results[i] = _episode_result(_row(info, i), cfg, seed + i, returns[i], steps[i],
                                         bool(terminated[i]), governed[i], probe.lengths[i])
        recorded |= ended
        episode_start = ended
    return PolicyEvaluation(name, [r for r in results if r is not None],
                            time.perf_counter() - t0)


def run_scalar_episode(policy: SupportsPredict, env: TetherFormationEnv, seed: int,
                       options: Mapping[str, Any] | None = None) -> EpisodeResult:
    """One episode of the scalar env reset with ``seed`` (the reference of the batch runs)."""
    obs, _ = env.reset(seed=seed, options=dict(options) if options else None)
    seed_policy_episodes(policy, [seed])
    ret = 0.0
    steps = 0
    governed = 0
    state = None
    start = np.ones(1, dtype=bool)
    probe = _WaypointProbe(env.config, 1)
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start,
                                       deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += reward
        steps += 1
        governed += info["governor_engaged"] > 0.5
        probe.update([info["time_days"]], [info["tether_length_m"]], [True])
        if terminated or truncated:
            return _episode_result(info.__getitem__, env.config, seed, ret, steps, terminated,
                                   governed, probe.lengths[0])


def evaluate(policies: Mapping[str, SupportsPredict | str] | Sequence[str], scenario: str,
             n_episodes: int = 100, seed: int = DEFAULT_SEED, *,
             options: Mapping[str, Any] | None = None, parallel: bool | None = None,
             progress: Callable[[str], None] | None = None,
             **overrides: Any) -> EvaluationResult:
    """Run ``n_episodes`` held-out episodes of each policy on ``scenario``.

    Args:
        policies: ``{label: policy}`` (a policy may also be a :func:`make_policy` spec), or a
            list of specs (each its own label).
        scenario: a registered id, a short name (``"HaloDeployment"``), a scenario name
            (``"halo_deployment"``) or a YAML path.
        n_episodes: episodes per policy; all of a policy's run at once, one per sub-env.
        seed: episode i is reset with ``seed + i`` (training uses small seeds).
        options: randomisation overrides of every reset (as ``env.reset(options=...)``).
        parallel: numba threads over the sub-envs (None: when n_episodes >= 64).
        progress: called with a line before and after each policy (None: silent).
        **overrides: scenario config overrides (``horizon_days=30``; ``success.*`` keys
            change the env's criterion).
    """
    if not (isinstance(n_episodes, int | np.integer) and n_episodes >= 1):
        raise ValueError(f"n_episodes = {n_episodes!r} must be an integer >= 1")
    if "criteria" in overrides:
        raise TypeError("evaluate() no longer takes criteria=: success is the env's "
                        "info['is_success'], set by the scenario's success section (pass "
                        "e.g. success={'max_phi_deviation_deg': 15} as an override)")
    env_id, scen = resolve_scenario(scenario)
    if isinstance(policies, Mapping):
        items = list(policies.items())
    else:
        if isinstance(policies, str):
            policies = [policies]
        items = [(str(p), p) for p in policies]
    if not items:
        raise ValueError("no policies to evaluate")
    venv = TetherFormationVectorEnv(int(n_episodes), scenario=scen,
                                    autoreset_mode=AutoresetMode.DISABLED, parallel=parallel,
                                    **overrides)
    try:
        cfg = venv.config
        built = [(name, make_policy(p, cfg) if isinstance(p, str | os.PathLike) else p)
                 for name, p in items]
        result = EvaluationResult(cfg.name, env_id, int(seed), int(n_episodes),
                                  dict(overrides), cfg)
        label = env_id.removeprefix("TetherGym/") if env_id else cfg.name
        for name, policy in built:
            if progress is not None:
                progress(f"[{label}] {name}: {n_episodes} episodes ...")
            ev = run_policy_batch(policy, venv, int(seed), options, name=name)
            result.policies[name] = ev
            if progress is not None:
                progress(f"[{label}] {name}: {100 * ev.success_rate:.0f} % success, return "
                         f"{ev.values('episode_return').mean():.3f} ({ev.wall_time_s:.1f} s)")
    finally:
        venv.close()
    return result


