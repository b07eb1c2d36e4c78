"""The training config: ``configs/train/<algo>.yaml`` (one block per scenario on top of
``default``), validated against the SB3 constructor's own signature, then merged with the
command-line flags (:func:`resolve_train_config`).

Every value that reaches SB3 is checked here first: a bad key or value raises
:class:`TrainConfigError` naming the key, the value and what is allowed ("did you mean").
"""

from __future__ import annotations

import copy
import difflib
import inspect
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.utils import LinearSchedule

from tether_gym.overrides import parse_assignment
from tether_gym.replay import short_name
from tether_gym.resources import train_config_dir

CONFIG_DIR = train_config_dir()
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}
RESIDUALS = ("none", "classical")


#: keys of a resolved training config that describe the run rather than a setting
_RUN_KEYS = ("algo", "scenario", "seed", "config_file")


class TrainConfigError(ValueError):
    """A bad flag or training-config value (the message names it and what is allowed)."""


# ------------------------------------------------------------------------------------------
# Training config: configs/train/<algo>.yaml, one block per scenario plus `default`
# ------------------------------------------------------------------------------------------
#: keys of train.py itself, with their defaults; every other key goes to the SB3 constructor
TRAIN_KEYS: dict[str, Any] = {
    "total_timesteps": 1_000_000,
    "n_envs": 16,
    "policy": "MlpPolicy",
    "norm_obs": False,
    "norm_reward": False,
    "clip_obs": 10.0,
    "checkpoint_freq": 100_000,
    "keep_checkpoints": 3,
    "checkpoint_replay_buffer": False,
    "n_eval_episodes": 20,
    "eval_seed": 10_000,
    "val_freq": 0,
    "val_episodes": 32,
    "val_seed": 5_000,
    "residual": "none",
    "residual_scale": 0.25,
    "device": "cpu",
    "env_overrides": {},
}
# SB3 constructor arguments that this script sets itself or that need Python objects
_SB3_RESERVED = {"self", "policy", "env", "tensorboard_log", "verbose", "seed", "device",
                 "_init_setup_model", "rollout_buffer_class", "rollout_buffer_kwargs",
                 "replay_buffer_class", "replay_buffer_kwargs"}
_POLICY_RESERVED = {"self", "observation_space", "action_space", "lr_schedule",
                    "features_extractor_class", "features_extractor_kwargs", "optimizer_class",
                    "normalize_images"}
ACTIVATIONS: dict[str, type[torch.nn.Module]] = {
    "tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU,
    "leaky_relu": torch.nn.LeakyReLU, "gelu": torch.nn.GELU, "silu": torch.nn.SiLU}
NOISE_TYPES = ("normal", "ornstein_uhlenbeck")


def sb3_defaults(algo: str) -> dict[str, Any]:
    """The SB3 constructor arguments a training YAML may set, with SB3's defaults."""
    params = inspect.signature(ALGOS[algo].__init__).parameters
    return {k: p.default for k, p in params.items() if k not in _SB3_RESERVED}


def policy_keys(algo: str, policy: str) -> list[str]:
    cls = ALGOS[algo].policy_aliases.get(policy)
    if cls is None:
        raise TrainConfigError(f"policy = {policy!r}: allowed "
                               f"{', '.join(ALGOS[algo].policy_aliases)}")
    params = inspect.signature(cls.__init__).parameters
    return [k for k in params if k not in _POLICY_RESERVED]


def _coerce_number(where: str, value: Any, integer: bool) -> int | float:
    # YAML 1.1 reads 3e-4 (no dot) as a string: accept the numeric strings, nothing else
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TrainConfigError(f"{where} = {value!r} has the wrong type: expected "
                               f"{'an integer' if integer else 'a number'}")
    if integer:
        if not float(value).is_integer():
            raise TrainConfigError(f"{where} = {value!r}: expected an integer")
        return int(value)
    return float(value)


#: SB3 arguments that also take a schedule, written as in rl-baselines3-zoo: ``lin_3e-4`` is a
#: linear decay from 3e-4 at the start of training to 0 at the end
SCHEDULE_KEYS = ("learning_rate", "clip_range")


def _check_value(where: str, key: str, value: Any, default: Any) -> Any:
    """Type-check one value against the type of its default."""
    if key in SCHEDULE_KEYS and isinstance(value, str) and value.startswith("lin_"):
        start = _coerce_number(where, value.removeprefix("lin_"), False)
        if not start > 0:
            raise TrainConfigError(f"{where} = {value!r}: lin_<start> needs a start > 0")
        return f"lin_{start!r}"
    if key == "train_freq" and isinstance(value, list | tuple):  # [n, "step" | "episode"]
        if len(value) != 2 or value[1] not in ("step", "episode"):
            raise TrainConfigError(f"{where} = {value!r}: expected an integer or "
                                   "[n, 'step' | 'episode']")
        return [_coerce_number(where, value[0], True), value[1]]
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise TrainConfigError(f"{where} = {value!r} has the wrong type: expected true or "
                                   "false")
        return value
    if isinstance(default, int):
        return _coerce_number(where, value, True)
    if isinstance(default, float):
        return _coerce_number(where, value, False)
    if isinstance(default, str):  # e.g. ent_coef: 'auto' or a number
        if isinstance(value, str):
            try:
                return float(value)
            except ValueError:
                return value
        return _coerce_number(where, value, False)
    if isinstance(default, dict) and not isinstance(value, Mapping):
        raise TrainConfigError(f"{where} = {value!r} has the wrong type: expected a mapping")
    return value


def _check_policy_kwargs(where: str, value: Any, algo: str, policy: str) -> dict:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise TrainConfigError(f"{where} = {value!r} has the wrong type: expected a mapping")
    allowed = policy_keys(algo, policy)
    for key, v in value.items():
        if key not in allowed:
            raise TrainConfigError(f"{where}: unknown key {key!r}; allowed keys of "
                                   f"policy_kwargs ({policy}): {', '.join(allowed)}")
        if key == "activation_fn" and v not in ACTIVATIONS:
            raise TrainConfigError(f"{where}.activation_fn = {v!r}: allowed "
                                   f"{', '.join(ACTIVATIONS)}")
    return dict(value)


def _check_action_noise(where: str, value: Any) -> dict | None:
    if value is None:
        return None
    if not isinstance(value, Mapping) or set(value) - {"type", "sigma"} \
            or value.get("type") not in NOISE_TYPES:
        raise TrainConfigError(f"{where} = {value!r}: expected null or {{type: "
                               f"{' | '.join(NOISE_TYPES)}, sigma: <number>}}")
    return {"type": value["type"],
            "sigma": _coerce_number(f"{where}.sigma", value.get("sigma", 0.1), False)}


def validate_block(block: Mapping, algo: str, where: str) -> dict[str, Any]:
    """Check the keys and value types of one training-config block; returns a copy."""
    if not isinstance(block, Mapping):
        raise TrainConfigError(f"{where} must be a mapping of settings, got {block!r}")
    defaults = {**TRAIN_KEYS, **sb3_defaults(algo)}
    out: dict[str, Any] = {}
    for key, value in block.items():
        if key not in defaults:
            close = difflib.get_close_matches(key, list(defaults), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise TrainConfigError(f"unknown key {key!r} in {where}{hint}; allowed keys: "
                                   f"{', '.join(defaults)}")
        at = f"{where}: {key}"
        if key == "policy_kwargs":
            out[key] = _check_policy_kwargs(at, value, algo,
                                            block.get("policy", TRAIN_KEYS["policy"]))
        elif key == "action_noise":
            out[key] = _check_action_noise(at, value)
        elif key == "env_overrides":
            if not isinstance(value, Mapping):
                raise TrainConfigError(f"{at} = {value!r}: expected a mapping of scenario "
                                       "settings")
            out[key] = dict(value)
        elif key == "residual":
            if value not in RESIDUALS:
                raise TrainConfigError(f"{at} = {value!r}: allowed {', '.join(RESIDUALS)}")
            out[key] = value
        elif value is None or defaults[key] is None:  # e.g. target_kl: null or a number
            out[key] = value
            if isinstance(value, str):
                try:
                    out[key] = float(value)
                except ValueError:
                    pass
        else:
            out[key] = _check_value(at, key, value, defaults[key])
    for key in ("total_timesteps", "n_envs", "checkpoint_freq", "keep_checkpoints",
                "val_episodes"):
        if key in out and out[key] < 1:
            raise TrainConfigError(f"{where}: {key} = {out[key]!r}: allowed an integer >= 1")
    if "val_freq" in out and out["val_freq"] < 0:
        raise TrainConfigError(f"{where}: val_freq = {out['val_freq']!r}: allowed an integer "
                               ">= 0 (0: no validation during training)")
    if "val_seed" in out and out["val_seed"] < 0:
        raise TrainConfigError(f"{where}: val_seed = {out['val_seed']!r}: allowed 0 .. "
                               "10000 - val_episodes")
    if "residual_scale" in out and not 0.0 < out["residual_scale"] <= 2.0:
        raise TrainConfigError(f"{where}: residual_scale = {out['residual_scale']!r}: allowed "
                               "(0, 2] (the model's action is scaled by it)")
    return out


def load_train_yaml(path: Path, algo: str) -> dict[str, dict]:
    """Read and validate every block of a training YAML (``yaml.safe_load``)."""
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise TrainConfigError(f"--config: cannot read {str(path)!r}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise TrainConfigError(f"--config: {str(path)!r} is not valid YAML: {exc}") from exc
    if not isinstance(data, Mapping):
        raise TrainConfigError(f"{path}: expected a mapping of scenario blocks, got {data!r}")
    from tether_gym.envs import SCENARIOS

    allowed = ["default"] + [short_name(i) for i in SCENARIOS]
    blocks = {}
    for name, block in data.items():
        if name not in allowed:
            raise TrainConfigError(f"unknown block {name!r} in {path}; allowed blocks: "
                                   f"{', '.join(allowed)}")
        blocks[name] = validate_block(block or {}, algo, f"{path.name}: {name}")
    return blocks


def _parse_assignment(flag: str, text: str) -> tuple[list[str], Any]:
    """``--set a.b=1`` -> ``(["a", "b"], 1)`` (dotted keys reach into mappings)."""
    try:
        key, value = parse_assignment(text, flag)
    except ValueError as exc:
        raise TrainConfigError(str(exc)) from None
    return key.split("."), value


def _assign(target: dict, path: list[str], value: Any) -> None:
    for part in path[:-1]:
        node = target.get(part)
        if not isinstance(node, dict):
            node = {}
            target[part] = node
        target = node
    target[path[-1]] = value


def train_config_path(config: str | None, algo: str) -> Path:
    """``--config``: a file, else a shipped config by name (``ppo_residual`` or
    ``ppo_residual.yaml``); without it the shipped ``<algo>.yaml``."""
    if config is None:
        return CONFIG_DIR / f"{algo}.yaml"
    path = Path(config)
    if path.is_file():
        return path
    shipped = CONFIG_DIR / (path.name if path.suffix == ".yaml" else f"{path.name}.yaml")
    if path.parent == Path(".") and shipped.is_file():
        return shipped
    names = ", ".join(sorted(p.stem for p in CONFIG_DIR.glob("*.yaml")))
    raise TrainConfigError(f"--config = {config!r}: no such file, nor a shipped training "
                           f"config (shipped: {names})")


def _display_path(path: Path) -> str:
    """A shipped config as ``configs/train/<name>`` (where it sits in the repository), any
    other file as its absolute path."""
    path = path.resolve()
    try:
        return str(Path("configs", "train", path.relative_to(CONFIG_DIR.resolve())))
    except ValueError:
        return str(path)


def resolve_train_config(args, env_id: str) -> dict[str, Any]:
    """Defaults <- ``default`` block <- scenario block <- flags; validated and complete.

    ``args`` is a :class:`tether_gym.training.args.Args` (which imports this module).
    """
    config_path = train_config_path(args.config, args.algo)
    blocks = load_train_yaml(config_path, args.algo)
    merged: dict[str, Any] = {**TRAIN_KEYS, **sb3_defaults(args.algo)}
    merged["env_overrides"] = {}
    for name in ("default", short_name(env_id)):
        for key, value in blocks.get(name, {}).items():
            if isinstance(value, dict) and isinstance(merged.get(key), dict):
                merged[key] = {**merged[key], **value}  # mappings merge one level deep
            else:
                merged[key] = value
    flags: list[tuple[str, dict[str, Any]]] = []
    for text in args.set:
        path, value = _parse_assignment("--set", text)
        one: dict[str, Any] = {}
        _assign(one, path, value)
        flags.append((f"--set {text}", one))
    for text in args.env_override:
        path, value = _parse_assignment("--env-override", text)
        one = {}
        _assign(one, path, value)
        flags.append((f"--env-override {text}", {"env_overrides": one}))
    for key in ("total_timesteps", "n_envs", "residual"):
        if getattr(args, key) is not None:
            flags.append((f"--{key.replace('_', '-')}", {key: getattr(args, key)}))
    for where, block in flags:
        if "policy_kwargs" in block:
            block = {"policy": merged["policy"], **block}
        for key, value in validate_block(block, args.algo, where).items():
            if isinstance(value, dict) and isinstance(merged.get(key), dict):
                merged[key] = {**merged[key], **value}
            else:
                merged[key] = value
    merged["policy_kwargs"] = merged.get("policy_kwargs") or {}
    if merged["val_seed"] + merged["val_episodes"] > 10_000:
        raise TrainConfigError(f"val_seed = {merged['val_seed']!r} with val_episodes = "
                               f"{merged['val_episodes']!r}: allowed val_seed 0 .. 10000 - "
                               "val_episodes (validation seeds stay below the held-out 10000+)")
    config_file = _display_path(config_path)
    return {"algo": args.algo, "scenario": env_id, "seed": args.seed,
            "config_file": config_file, **merged}


def sb3_kwargs(cfg: Mapping[str, Any], n_actions: int) -> dict[str, Any]:
    """The resolved config's SB3 constructor arguments, as Python objects."""
    kwargs = {k: copy.deepcopy(cfg[k]) for k in sb3_defaults(cfg["algo"]) if k in cfg}
    pk = kwargs.get("policy_kwargs") or {}
    if "activation_fn" in pk:
        pk["activation_fn"] = ACTIVATIONS[pk["activation_fn"]]
    kwargs["policy_kwargs"] = pk or None
    for key in SCHEDULE_KEYS:  # "lin_<start>": start -> 0 over the run (SB3's progress)
        if isinstance(kwargs.get(key), str) and kwargs[key].startswith("lin_"):
            kwargs[key] = LinearSchedule(float(kwargs[key].removeprefix("lin_")), 0.0, 1.0)
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    noise = kwargs.get("action_noise")
    if noise is not None:
        cls = NormalActionNoise if noise["type"] == "normal" else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = cls(mean=np.zeros(n_actions),
                                     sigma=noise["sigma"] * np.ones(n_actions))
    return kwargs


