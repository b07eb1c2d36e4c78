"""Native vector environment: B formations advanced by one call of the compiled kernel."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import core
from .config import ScenarioConfig
from .formation_env import (
    check_reset_options,
    goal_reward_function,
    observation_space,
    resolve_config,
    spec_with_horizon,
    validate_actions,
)

_REASONS = np.array(core.TERMINATION_REASONS, dtype=object)


class TetherFormationVectorEnv(VectorEnv):
    """``num_envs`` independent formations of one scenario, stepped together.

    Same scenario, spaces, reward and episode end as :class:`TetherFormationEnv`; sub-env i
    reset with seed s + i reproduces a scalar env reset with seed s + i exactly (same states,
    observations, rewards and infos), whatever ``num_envs`` and threading.

    Autoreset (``metadata["autoreset_mode"]``, per instance):

    - ``AutoresetMode.NEXT_STEP`` (default, as gymnasium's SyncVectorEnv): the step that ends an
      episode returns its last observation; the *next* ``step`` resets that sub-env (its
      action is ignored) and returns the first observation with reward 0 and
      terminated = truncated = False.
    - ``AutoresetMode.SAME_STEP``: the sub-env is reset in the step that ends it; the returned
      observation is the new episode's first, and ``info["final_obs"]`` / ``info["final_info"]``
      (masks ``info["_final_obs"]`` / ``info["_final_info"]``) hold the last one.  The SB3
      adapter (:class:`~tether_gym.envs.sb3.SB3VecEnv`) uses this mode.
    - ``AutoresetMode.DISABLED``: no automatic reset; an ended sub-env is frozen (not
      stepped; its action is ignored, it returns its last observation with reward 0 and both
      flags False) until ``reset(options={"reset_mask": m})``.  Batch evaluation uses this:
      one episode per sub-env, stepped until all have ended.

    ``info`` is a dict of arrays over the sub-envs (with gymnasium's ``_key`` masks): every
    reward term, every SI metric, the per-tether arrays (B, N) and ``termination_reason``.

    Args:
        num_envs: number of formations B >= 1.
        scenario, config, max_episode_steps, **overrides: as :class:`TetherFormationEnv`
            (``gym.make_vec(id, B, max_episode_steps=K)`` in the default or
            ``"vector_entry_point"`` mode passes K here: every sub-env truncates itself after K
            steps, and ``spec.max_episode_steps`` states the horizon).
        autoreset_mode: see above.
        parallel: numba threads over formations (None: when B >= 64); results do not depend
            on it.
        render_mode: ``None`` or ``"rgb_array"`` (a tuple of one frame per sub-env).
    """

    _spec = None  # see the spec property

    def __init__(self, num_envs: int = 1, scenario: str | os.PathLike | None = None,
                 config: str | os.PathLike | Mapping | ScenarioConfig | None = None,
                 render_mode: str | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 parallel: bool | None = None, max_episode_steps: int | None = None,
                 **overrides: Any):
        if not (isinstance(num_envs, int | np.integer) and num_envs >= 1):
            raise ValueError(f"num_envs = {num_envs!r} must be an integer >= 1")
        if isinstance(autoreset_mode, str):
            try:
                autoreset_mode = AutoresetMode(autoreset_mode)
            except ValueError:
                raise ValueError(f"autoreset_mode = {autoreset_mode!r}: allowed "
                                 f"{[m.value for m in AutoresetMode]}") from None
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {render_mode!r} is not supported: allowed None or "
                             "'rgb_array'")
        self.config = resolve_config(scenario, config, max_episode_steps, overrides)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": 15,
                         "autoreset_mode": autoreset_mode}
        self.autoreset_mode = autoreset_mode
        self._batch = core.FormationBatch(self.config, self.num_envs, parallel=parallel)
        n = self.config.n_tethers
        self.n_tethers = n
        a = self._batch.action_size
        self.single_action_space = spaces.Box(-1.0, 1.0, (a,), np.float32)
        self.single_observation_space = observation_space(self._batch)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs: list[np.random.Generator] = [seeding.np_random()[0]
                                                 for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._ones = np.ones(self.num_envs, dtype=bool)
        self._ones.setflags(write=False)
        self._reset_done = False
        self._action_shape = (self.num_envs, a)
        self._last_options: list[Mapping | None] = [None] * self.num_envs

    @property
    def horizon_steps(self) -> int:
        """Control steps per episode (every sub-env truncates itself after them)."""
        return self._batch.horizon_steps

    @property
    def spec(self):
        return self._spec

    @spec.setter
    def spec(self, value):
        # make_vec copies the registered max_episode_steps (None); state the env's own horizon
        self._spec = spec_with_horizon(value, self.horizon_steps)

    # ---------------------------------------------------------------------------------------
    def _seeds(self, seed) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, int | np.integer):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed has {len(seeds)} entries, expected num_envs = "
                             f"{self.num_envs} (or one int: seeds s, s+1, ...)")
        return seeds

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None):
        """Reset every sub-env (or those in ``options["reset_mask"]``).

        ``seed``: an int s seeds sub-env i with s + i; a list gives one seed per sub-env.
        ``options``: randomisation overrides for this episode (as the scalar env), plus an
        optional ``reset_mask`` (B,) bool.
        """
        # everything is validated before any generator or state changes: a reset that raises
        # leaves the sub-envs and their random streams as they were
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"options must be a dict of randomization keys (and reset_mask), "
                             f"got {options!r}")
        opts = dict(options or {})
        mask = opts.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape "
                                 f"({self.num_envs},), got {mask!r}")
        check_reset_options(self._batch, opts)
        seeds = self._seeds(seed)
        members = [int(i) for i in np.flatnonzero(mask)]
        new_rngs = {i: seeding.np_random(seeds[i])[0] for i in members
                    if seeds[i] is not None or not self._reset_done}
        for i, rng in new_rngs.items():
            self._rngs[i] = rng
        for i in members:
            self._batch.reset_member(i, self._rngs[i], opts)
            self._last_options[i] = opts
        if seed is not None:
            self._np_random_seed = seeds[0]
        self._reset_done = True
        self._autoreset[mask] = False
        return self._observations(), self._infos()

    def step(self, actions):
        if not self._reset_done:
            raise RuntimeError("call reset() before step()")
        a = validate_actions(actions, self._action_shape)
        batch = self._batch
        resetting = self._autoreset.copy()
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and resetting.any():
            active = ~resetting
        elif self.autoreset_mode == AutoresetMode.DISABLED and resetting.any():
            active = ~resetting  # ended sub-envs are frozen until reset
            resetting[:] = False
        else:
            active = np.ones(self.num_envs, dtype=bool)
            resetting[:] = False
        batch.step(a, active)
        terms = batch.terms
        rewards = terms[:, 0].copy()
        for k in range(1, terms.shape[1]):  # the scalar env's order of summation
            rewards += terms[:, k]
        terminated = (batch.reason != core.REASON_NONE) & active
        truncated = batch.truncated & ~terminated & active
        done = terminated | truncated
        infos = self._infos()
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            for i in np.flatnonzero(resetting):
                batch.reset_member(int(i), self._rngs[i], self._last_options[i])
            if resetting.any():
                rewards[resetting] = 0.0
                infos = self._infos()
            self._autoreset = done
            obs = self._observations()
        elif self.autoreset_mode == AutoresetMode.SAME_STEP:
            obs = self._observations()
            if done.any():
                final_obs = np.empty(self.num_envs, dtype=object)
                final_obs[:] = [None] * self.num_envs
                for i in np.flatnonzero(done):
                    final_obs[i] = (obs[i].copy() if isinstance(obs, np.ndarray)
                                    else {k: v[i].copy() for k, v in obs.items()})
                final_info = infos
                for i in np.flatnonzero(done):
                    batch.reset_member(int(i), self._rngs[i], self._last_options[i])
                obs = self._observations()
                infos = self._infos()
                infos["final_obs"] = final_obs
                infos["_final_obs"] = done.copy()
                infos["final_info"] = final_info
                infos["_final_info"] = done.copy()
        else:
            self._autoreset |= done
            rewards[~active] = 0.0
            obs = self._observations()
        return obs, rewards, terminated, truncated, infos

    def _observations(self):
        b = self._batch
        if not b.goal_on:
            return b.obs.copy()
        return b.goal_observation(np.arange(self.num_envs),
                                  self.config.goal.goal_observation == "flat")

    @property
    def compute_reward(self):
        """Goal-conditioned scenarios: the reward of transitions (vectorised;
        :func:`tether_gym.envs.goal.compute_reward`), equal to the env's for its goal."""
        return goal_reward_function(self._batch)

    def _infos(self) -> dict[str, Any]:
        b = self._batch
        ones = self._ones
        out = b.output
        terms = out.terms.copy()
        metrics = out.metrics.copy()
        tm = out.tm.copy()
        info: dict[str, Any] = {}
        for k, key in enumerate(core.REWARD_KEYS):
            info[key] = terms[:, k]
            info[f"_{key}"] = ones
        for k, key in enumerate(core.METRICS):
            info[key] = metrics[:, k]
            info[f"_{key}"] = ones
        for k, key in enumerate(core.TETHER_METRICS):
            info[key] = tm[:, k, :]
            info[f"_{key}"] = ones
        cost = b.costs(metrics)
        for k, key in enumerate(core.COST_KEYS):
            info[key] = cost[:, k]
            info[f"_{key}"] = ones
        info["cost"] = cost.sum(axis=1)
        info["_cost"] = ones
        info["termination_reason"] = _REASONS[out.reason]
        info["_termination_reason"] = ones
        info["is_success"] = out.success.copy()
        info["_is_success"] = ones
        failures = np.full(self.num_envs, "", dtype=object)
        for i in np.flatnonzero(out.failures):  # only ended, failed episodes have text
            failures[i] = core.failure_text(int(out.failures[i]), str(_REASONS[out.reason[i]]))
        info["success_failures"] = failures
        info["_success_failures"] = ones
        if b.goal_on:
            for key, value in b.goal_info(np.arange(self.num_envs)).items():
                info[key] = value
                info[f"_{key}"] = ones
        return info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        from tether_gym.physics import units

        from .render import render_frame

        b = self._batch
        n = self.n_tethers
        frames = []
        track = b.reference.track_km(256)
        for i in range(self.num_envs):
            u = b.y[i, 6:].reshape(n, 6)[:, :3]
            vectors = u * units.nd_to_m(b.l[i])[:, None]
            frames.append(render_frame(vectors, b.tens[i] > 0.0, track,
                                       b.y[i, :3] * units.LENGTH_UNIT_M / 1000.0))
        return tuple(frames)

    # state access (tests, replay, controllers)
    @property
    def states(self) -> np.ndarray:
        """(B, 6+6N) copy of the internal physics states."""
        return self._batch.y.copy()

    @property
    def reference_halo(self):
        """The reference orbit the parents fly (shared by every sub-env)."""
        return self._batch.reference

    @property
    def mass_ratios(self) -> np.ndarray:
        """(B, N) each sub-env's subsatellite mass ratios mu_i = m_i / total mass."""
        return self._batch.state.mu.copy()

    @property
    def elapsed_steps(self) -> np.ndarray:
        """(B,) control steps since each sub-env's reset."""
        return self._batch.steps.copy()

    @property
    def tether_length_m(self) -> np.ndarray:
        from tether_gym.physics import units

        return units.nd_to_m(self._batch.l)

    @property
    def tether_rate_m_s(self) -> np.ndarray:
        """(B, N) reel rates l_i' [m/s]."""
        from tether_gym.physics import units

        return units.nd_to_m_s(self._batch.ld)

    @property
    def time_days(self) -> np.ndarray:
        """(B,) time since each sub-env's reset [days]."""
        from tether_gym.physics import units

        return units.tau_to_days(self._batch.steps * self._batch.dt)

    @property
    def parent_position_km(self) -> np.ndarray:
        """(B, 3) parent positions in the rotating frame [km]."""
        from tether_gym.physics import units

        return self._batch.y[:, :3] * units.LENGTH_UNIT_M / 1000.0

    def reel_action(self, rate_m_s) -> np.ndarray:
        """Action components (before clipping) commanding reel rates ``rate_m_s`` [m/s]."""
        return self._batch.reel_action(rate_m_s)

    def thrust_action(self, force_newton) -> np.ndarray:
        """Action components commanding a parent thrust ``force_newton`` [N] (x, y, z)."""
        return self._batch.thrust_action(force_newton)
