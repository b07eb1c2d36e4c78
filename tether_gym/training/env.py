"""The training env: SB3VecEnv over the native batch, the optional classical residual, and
VecNormalize."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from tether_gym.agents.classical import ClassicalController
from tether_gym.agents.residual import ResidualVecEnv
from tether_gym.envs import ConfigError
from tether_gym.envs.sb3 import SB3VecEnv
from tether_gym.training.config import TrainConfigError


# ------------------------------------------------------------------------------------------
# Env: SB3VecEnv over the native batch -> optional classical residual -> VecNormalize
# ------------------------------------------------------------------------------------------
def make_base_policy(scenario_config):
    """The classical controller the residual corrects (as ``agents.sb3_policy`` rebuilds it)."""
    return ClassicalController(scenario_config)


def training_overrides(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The scenario overrides of the training envs: ``env_overrides``, then ``train_reward``
    (reward keys for training only; validation and evaluation use ``env_overrides`` alone)."""
    over = dict(cfg["env_overrides"])
    reward = dict(cfg.get("train_reward") or {})
    if reward and isinstance(over.get("reward"), Mapping):
        over["reward"] = {**over["reward"], **reward}
    else:
        over.update(reward)
    return over


def make_env(cfg: Mapping[str, Any], seed: int) -> tuple[VecEnv, SB3VecEnv]:
    """The (wrapped) training env and the SB3VecEnv under it."""
    try:
        base = SB3VecEnv(cfg["scenario"], cfg["n_envs"], **training_overrides(cfg))
    except ConfigError as exc:
        raise TrainConfigError(f"env_overrides / train_reward / --env-override: {exc}"
                               ) from exc
    base.seed(seed)
    venv: VecEnv = base
    if cfg["residual"] == "classical":
        venv = ResidualVecEnv(venv, make_base_policy(base.config), cfg["residual_scale"])
    return venv, base


def wrap_normalize(venv: VecEnv, cfg: Mapping[str, Any]) -> VecEnv:
    if not (cfg["norm_obs"] or cfg["norm_reward"]):
        return venv
    return VecNormalize(venv, norm_obs=cfg["norm_obs"], norm_reward=cfg["norm_reward"],
                        clip_obs=cfg["clip_obs"], gamma=cfg["gamma"])
