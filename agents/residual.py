"""Residual policy learning: the agent's action is added to a base controller's.

An SB3 agent trained on :class:`ResidualVecEnv` outputs a correction a_RL in [-1, 1]; the env
receives clip(a_base + scale * a_RL, -1, 1), with a_base the classical controller's action for
the same observation (Johannink et al. 2019, "Residual Reinforcement Learning for Robot
Control"; Silver et al. 2018, "Residual Policy Learning").  At a_RL = 0 the agent is exactly
the base controller, so training starts from it instead of from random reel commands.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper


def residual_action(base_actions, model_actions, scale: float) -> np.ndarray:
    """clip(base + scale * model, -1, 1) as float32."""
    out = np.asarray(base_actions, dtype=np.float64) + float(scale) * np.asarray(
        model_actions, dtype=np.float64)
    return np.clip(out, -1.0, 1.0).astype(np.float32)


class ResidualVecEnv(VecEnvWrapper):
    """SB3 VecEnv wrapper that adds ``scale`` x the agent's action to ``base_policy``'s.

    Args:
        venv: the SB3 VecEnv (e.g. :class:`tether_gym.envs.sb3.SB3VecEnv`), *before* any
            observation normalisation (the base controller reads raw observations).
        base_policy: anything with SB3's ``predict(obs, deterministic=True)``.
        scale: weight of the agent's action, in (0, 2].
    """

    def __init__(self, venv: VecEnv, base_policy, scale: float = 0.5):
        if not 0.0 < float(scale) <= 2.0:
            raise ValueError(f"residual scale = {scale!r} is out of range: allowed (0, 2]")
        super().__init__(venv)
        self.base_policy = base_policy
        self.scale = float(scale)
        self._obs: np.ndarray | None = None

    def reset(self):
        self._obs = self.venv.reset()
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        base, _ = self.base_policy.predict(self._obs, deterministic=True)
        self.venv.step_async(residual_action(base, actions, self.scale))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs  # after autoreset: the next episode's first observation, as SB3 sees
        return obs, rewards, dones, infos
