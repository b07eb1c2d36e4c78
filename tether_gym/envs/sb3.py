"""Stable-Baselines3 ``VecEnv`` over the native batched environment (no per-env Python loop).

SB3 expects its own vectorised API (``step_async``/``step_wait``, ``dones``, a list of info
dicts with ``terminal_observation`` and ``TimeLimit.truncated``, resets within the step).
:class:`SB3VecEnv` provides it on top of :class:`TetherFormationVectorEnv` in same-step
autoreset mode, so ``PPO("MlpPolicy", SB3VecEnv("TetherGym/HaloDeployment-v1", 16))`` trains
on one compiled call per step.  Each info dict also carries ``"episode": {"r", "l", "t"}`` when
an episode ends (as SB3's ``Monitor``/``VecMonitor`` would write), the scalar SI metrics,
every ``reward_<term>``, ``termination_reason`` and, when the env reports them,
``is_success`` (SB3 logs its mean as ``rollout/success_rate``) and ``success_failures``.

Monitor: the adapter does what SB3's ``Monitor`` does for every sub-env (``info["episode"]``
with the undiscounted return, the length and the wall time at each episode end, and
``get_episode_rewards``/``_lengths``/``_times``/``get_total_steps`` through ``env_method``), so
``env_is_wrapped(Monitor)`` answers True: ``evaluate_policy`` then reads the true episode
returns from ``info["episode"]`` (unchanged by ``VecNormalize`` or other wrappers above) and
does not warn.  It writes no Monitor CSV file; wrap it in ``VecMonitor(venv, filename)`` for
one (which warns, truthfully, that it overwrites these statistics).

Sub-envs are rows of one batch, not separate env objects.  ``get_attr`` returns row i's value
for the scalar env's state attributes (``state``, ``tether_length_m``, ``tether_rate_m_s``,
``time_days``, ``parent_position_km``) and the batch's shared value for anything else (the
config, spaces, ``render_mode``...).  ``env_method`` acts once per index on its row for
``render``, ``reel_action``, ``thrust_action``, ``compute_reward`` (goal-conditioned
scenarios; what ``HerReplayBuffer`` calls) and Monitor's accessors, and raises otherwise;
``set_attr`` always raises: settings are shared by the batch and fixed at construction.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from . import core
from .vector_env import TetherFormationVectorEnv

_SCALAR_KEYS = core.REWARD_KEYS + core.METRICS + core.COST_KEYS + ("cost",)
#: optional keys of the vector env's info copied into each sub-env's info dict
_OPTIONAL_KEYS = (("is_success", bool), ("success_failures", str))
#: the scalar env's attributes that differ between sub-envs -> the vector env's (B, ...) one
_ROW_ATTRS = {"state": "states", "tether_length_m": "tether_length_m",
              "tether_rate_m_s": "tether_rate_m_s", "time_days": "time_days",
              "parent_position_km": "parent_position_km"}
#: methods that env_method calls once per index; the others act on the whole batch
_ROW_METHODS = ("render", "reel_action", "thrust_action", "compute_reward",
                "get_episode_rewards", "get_episode_lengths", "get_episode_times",
                "get_total_steps")
#: goal-conditioned scenarios: the vector env's goal info keys copied into each sub-env's info
_GOAL_KEYS = ("previous_achieved_goal", "goal_constraints_held", "goal_at_end",
              "goal_budget_steps", "goal_reached", "goal_lengths_m", "goal_spin_nmean",
              "goal_budget_days", "goal_kind")


class SB3VecEnv(VecEnv):
    """SB3 view of ``num_envs`` formations.

    Args:
        env_id_or_scenario: a registered id (``"TetherGym/HaloDeployment-v1"``), a scenario
            name or a YAML path.
        num_envs: B.
        **kwargs: passed to :class:`TetherFormationVectorEnv` (overrides, ``parallel``,
            ``render_mode``).
    """

    def __init__(self, env_id_or_scenario: str, num_envs: int = 1, **kwargs: Any):
        scenario = env_id_or_scenario
        if env_id_or_scenario in gym.registry:
            spec = gym.spec(env_id_or_scenario)
            scenario = spec.kwargs.get("scenario", scenario)
        kwargs.pop("autoreset_mode", None)
        self.venv = TetherFormationVectorEnv(num_envs, scenario=scenario,
                                             autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
        self.render_mode = self.venv.render_mode
        super().__init__(num_envs, self.venv.single_observation_space,
                         self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._ep_return = np.zeros(num_envs)
        self._ep_length = np.zeros(num_envs, dtype=np.int64)
        self._t_start = time.perf_counter()
        # Monitor's per-env history
        self._total_steps = np.zeros(num_envs, dtype=np.int64)
        self._episode_returns: list[list[float]] = [[] for _ in range(num_envs)]
        self._episode_lengths: list[list[int]] = [[] for _ in range(num_envs)]
        self._episode_times: list[list[float]] = [[] for _ in range(num_envs)]

    @property
    def config(self):
        return self.venv.config

    def reset(self):
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        options = self._options[0] if self._options and self._options[0] else None
        obs, infos = self.venv.reset(seed=seeds, options=options)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        self._ep_return[:] = 0.0
        self._ep_length[:] = 0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        # no dtype conversion here: the vector env validates (and rejects bool, complex...)
        shape = (self.num_envs, self.action_space.shape[0])
        if isinstance(actions, np.ndarray) and actions.shape != shape \
                and actions.size == shape[0] * shape[1]:
            actions = actions.reshape(shape)
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = terminated | truncated
        self._ep_return += rewards
        self._ep_length += 1
        self._total_steps += 1
        src = infos.get("final_info", infos) if dones.any() else infos
        table = np.stack([src[k] for k in _SCALAR_KEYS], axis=1).tolist()
        reasons = src["termination_reason"]
        optional = []
        for key, cast in _OPTIONAL_KEYS:
            if key in src:
                mask = src.get(f"_{key}")
                optional.append((key, [cast(v) for v in np.asarray(src[key]).tolist()],
                                 None if mask is None or np.all(mask) else mask))
        goal = [(k, src[k]) for k in _GOAL_KEYS if k in src]
        out: list[dict] = []
        for i in range(self.num_envs):
            d = dict(zip(_SCALAR_KEYS, table[i], strict=True))
            d["termination_reason"] = reasons[i]
            for key, values in goal:
                v = values[i]
                d[key] = v.copy() if isinstance(v, np.ndarray) else v.item() \
                    if isinstance(v, np.generic) else v
            for key, values, mask in optional:
                if mask is None or mask[i]:
                    d[key] = values[i]
            d["TimeLimit.truncated"] = bool(truncated[i])
            if dones[i]:
                d["terminal_observation"] = infos["final_obs"][i]
                r, n, t = (float(self._ep_return[i]), int(self._ep_length[i]),
                           round(time.perf_counter() - self._t_start, 6))
                d["episode"] = {"r": r, "l": n, "t": t}
                self._episode_returns[i].append(r)
                self._episode_lengths[i].append(n)
                self._episode_times[i].append(t)
                self._ep_return[i] = 0.0
                self._ep_length[i] = 0
            out.append(d)
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    # the sub-envs are rows of one batch (see the module docstring)
    def _indices(self, indices: VecEnvIndices) -> list[int]:
        out = []
        for i in self._get_indices(indices):
            if not (isinstance(i, int | np.integer) and -self.num_envs <= i < self.num_envs):
                raise IndexError(f"sub-env index {i!r} is out of range for num_envs = "
                                 f"{self.num_envs}")
            out.append(int(i) % self.num_envs)
        return out

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = self._indices(indices)
        if attr_name in _ROW_ATTRS:
            rows = getattr(self.venv, _ROW_ATTRS[attr_name])
            return [rows[i] for i in idx]
        value = getattr(self.venv, attr_name)  # shared by the batch
        return [value for _ in idx]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._indices(indices)
        raise AttributeError(
            f"cannot set {attr_name!r} on sub-envs of SB3VecEnv: its {self.num_envs} sub-envs are "
            "rows of one TetherFormationVectorEnv batch and share its config (frozen), spaces, "
            "render_mode and every other attribute, all fixed at construction; create a new "
            "SB3VecEnv with the setting as an override instead")

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None,
                   **method_kwargs) -> list[Any]:
        idx = self._indices(indices)
        if method_name not in _ROW_METHODS:
            raise AttributeError(
                f"env_method({method_name!r}) is not available per sub-env: the "
                f"{self.num_envs} sub-envs of SB3VecEnv are rows of one "
                "TetherFormationVectorEnv batch, not separate envs; reset, step, seed, close "
                "and the config act on the whole batch (call them on SB3VecEnv or its .venv). "
                f"Per sub-env methods: {', '.join(_ROW_METHODS)}")
        if method_name == "render":
            if method_args or method_kwargs:
                raise TypeError("render() takes no arguments")
            frames = self.venv.render()
            return [None if frames is None else frames[i] for i in idx]
        if method_name in ("reel_action", "thrust_action", "compute_reward"):
            # a pure function of the shared config: the same answer for every row
            method = getattr(self.venv, method_name)
            return [method(*method_args, **method_kwargs) for _ in idx]
        if method_args or method_kwargs:
            raise TypeError(f"{method_name}() takes no arguments")
        history = {"get_episode_rewards": self._episode_returns,
                   "get_episode_lengths": self._episode_lengths,
                   "get_episode_times": self._episode_times}
        if method_name == "get_total_steps":
            return [int(self._total_steps[i]) for i in idx]
        return [list(history[method_name][i]) for i in idx]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper],
                       indices: VecEnvIndices = None) -> list[bool]:
        # Monitor's statistics are built in (see the module docstring); no other wrapper is
        return [wrapper_class is Monitor for _ in self._indices(indices)]
