"""Stable-Baselines3 ``VecEnv`` over the native batched environment (no per-env Python loop).

SB3 expects its own vectorised API (``step_async``/``step_wait``, ``dones``, a list of info
dicts with ``terminal_observation`` and ``TimeLimit.truncated``, resets within the step).
:class:`SB3VecEnv` provides it on top of :class:`TetherFormationVectorEnv` in same-step
autoreset mode, so ``PPO("MlpPolicy", SB3VecEnv("TetherGym/HaloDeployment-v1", 16))`` trains
on one compiled call per step.  Each info dict also carries ``"episode": {"r", "l", "t"}`` when
an episode ends (as SB3's ``Monitor``/``VecMonitor`` would write), the scalar SI metrics,
every ``reward_<term>`` and ``termination_reason``.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from . import core
from .vector_env import TetherFormationVectorEnv

_SCALAR_KEYS = core.REWARD_KEYS + core.METRICS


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
        src = infos.get("final_info", infos) if dones.any() else infos
        table = np.stack([src[k] for k in _SCALAR_KEYS], axis=1).tolist()
        reasons = src["termination_reason"]
        out: list[dict] = []
        for i in range(self.num_envs):
            d = dict(zip(_SCALAR_KEYS, table[i], strict=True))
            d["termination_reason"] = reasons[i]
            d["TimeLimit.truncated"] = bool(truncated[i])
            if dones[i]:
                d["terminal_observation"] = infos["final_obs"][i]
                d["episode"] = {"r": float(self._ep_return[i]), "l": int(self._ep_length[i]),
                                "t": round(time.perf_counter() - self._t_start, 6)}
                self._ep_return[i] = 0.0
                self._ep_length[i] = 0
            out.append(d)
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    # the sub-envs are rows of one batch: attributes are the batch's, shared by all rows
    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        return self._get_indices(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"cannot set {attr_name!r} on individual sub-envs of a batched env; "
                             "create a new SB3VecEnv with the setting as an override")

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None,
                   **method_kwargs) -> list[Any]:
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper],
                       indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]
