"""The training config: ``configs/train/<algo>.yaml`` (one block per scenario on top of
``default``), validated against the SB3 constructor's own signature, then merged with the
command-line flags (:func:`resolve_train_config`).

Every value that reaches SB3 is checked here first: a bad key or value raises
:class:`TrainConfigError` naming the key, the value and what is allowed ("did you mean").
"""

from __future__ import annotations

import copy
import difflib
import functools
import inspect
import json
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
import torch
import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.utils import LinearSchedule

from tether_gym.agents.sb3_policy import MAP_FIELDS, NO_MAP
from tether_gym.envs.config import RewardConfig
from tether_gym.overrides import parse_assignment, yaml_number
from tether_gym.replay import short_name
from tether_gym.resources import train_config_dir

CONFIG_DIR = train_config_dir()
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}
RESIDUALS = ("none", "classical")


#: keys of a resolved training config that describe the run rather than a setting
_RUN_KEYS = ("algo", "scenario", "seed", "config_file")

#: training keys of the agent-side action maps (action_frame, reel_action, reel_frame and
#: their parameters), removed with the maps: the v2 tasks shape their actions in the env.  A
#: training YAML or flag that sets one is refused with :func:`removed_key_message`.
REMOVED_KEYS = MAP_FIELDS


class TrainConfigError(ValueError):
    """A bad flag or training-config value (the message names it and what is allowed)."""


def removed_key_message(key: str, where: str) -> str:
    """What a config that sets the removed training key ``key`` is told."""
    return (f"{where}: {key!r} is no longer a training key: it belonged to the agent-side "
            "action maps, which were removed because the v2 tasks (TetherGymPreview/<Task>-v2, "
            "trained with configs/train/ppo_v2.yaml) shape their actions in the env "
            "themselves; delete the key")


def drop_removed_keys(settings: Mapping[str, Any], where: str) -> dict[str, Any]:
    """A saved run's settings (its config.yaml) without the removed map keys, when they say
    "no map" (runs trained before the removal record them all); a run trained through a map
    is refused, naming the key, since its model cannot act right without it."""
    for key, plain in NO_MAP.items():
        if settings.get(key) not in (None, plain):
            raise TrainConfigError(
                f"{where}: {key} = {settings[key]!r}: the run was trained through an "
                "agent-side action map, which tether-gym no longer has (the v2 tasks shape "
                "their actions in the env); it cannot be resumed (allowed: "
                f"{key} = {plain!r} or absent)")
    return {k: v for k, v in settings.items() if k not in REMOVED_KEYS}


# ------------------------------------------------------------------------------------------
# Training config: configs/train/<algo>.yaml, one block per scenario plus `default`.  One
# pydantic model per algorithm (:func:`train_model`): train.py's own keys (TrainSettings) plus
# the SB3 constructor's, typed from SB3's defaults, bounded where SB3's meaning bounds them.
# ------------------------------------------------------------------------------------------
def _integral(v: Any) -> Any:
    v = yaml_number(v)
    return int(v) if isinstance(v, float) and v.is_integer() else v


def _int(description: str = "", unit: str = "", **bounds) -> Any:
    """An integer setting's type (an integral float, ``2.0e6``, is an integer)."""
    extra = {"x-unit": unit} if unit else None
    shown = Annotated[int, Field(**bounds)]  # the JSON Schema's view (YAML writes numbers)
    return Annotated[int, BeforeValidator(_integral, json_schema_input_type=shown),
                     Field(strict=True, description=description, json_schema_extra=extra,
                           **bounds)]


def _float(description: str = "", **bounds) -> Any:
    """A finite number setting's type (a numeric string from YAML 1.1 is a number)."""
    shown = Annotated[float, Field(**bounds)]
    return Annotated[float, BeforeValidator(yaml_number, json_schema_input_type=shown),
                     Field(strict=True, allow_inf_nan=False, description=description,
                           **bounds)]


def _bool(description: str = "") -> Any:
    return Annotated[bool, Field(strict=True, description=description)]


#: SB3 arguments that also take a schedule, written as in rl-baselines3-zoo: ``lin_3e-4`` is a
#: linear decay from 3e-4 at the start of training to 0 at the end; ``lin_3e-4_from_0.6``
#: (not the zoo's) holds 3e-4 for the first 60 % of the run and decays linearly to 0 over
#: the rest
SCHEDULE_KEYS = ("learning_rate", "clip_range")


def _lin_parts(text: str) -> tuple[str, str | None]:
    """``lin_<start>[_from_<hold>]`` as its start and hold texts (hold None if absent)."""
    body, sep, hold = text.removeprefix("lin_").partition("_from_")
    return body, (hold if sep else None)


def _schedule(v: Any) -> Any:
    if isinstance(v, str) and v.startswith("lin_"):
        body, hold = _lin_parts(v)
        start = yaml_number(body)
        if isinstance(start, str):
            raise ValueError("lin_<start> needs a number as its start")
        if not start > 0:
            raise ValueError("lin_<start> needs a start > 0")
        if hold is None:
            return f"lin_{float(start)!r}"
        fraction = yaml_number(hold)
        if isinstance(fraction, str) or not 0.0 <= fraction < 1.0:
            raise ValueError("lin_<start>_from_<fraction> needs 0 <= fraction < 1 (the part "
                             "of the run the start is held for)")
        return f"lin_{float(start)!r}_from_{float(fraction)!r}"
    return v


class HeldLinearSchedule:
    """``lin_<start>_from_<hold>``: ``start`` while the run's progress (1 − SB3's
    ``progress_remaining``) is below ``hold``, then linearly to 0 at the end of the run.
    ``hold = 0`` is the zoo's ``lin_<start>``."""

    def __init__(self, start: float, hold: float) -> None:
        self.start, self.hold = float(start), float(hold)

    def __call__(self, progress_remaining: float) -> float:
        progress = 1.0 - progress_remaining
        if progress <= self.hold:
            return self.start
        return self.start * max(0.0, 1.0 - (progress - self.hold) / (1.0 - self.hold))

    def __repr__(self) -> str:
        return f"HeldLinearSchedule(start={self.start}, hold={self.hold})"


def schedule(text: str) -> Any:
    """The SB3 schedule of a normalised ``lin_<start>[_from_<hold>]``."""
    body, hold = _lin_parts(text)
    if hold is None:
        return LinearSchedule(float(body), 0.0, 1.0)
    return HeldLinearSchedule(float(body), float(hold))


class NoiseSpec(BaseModel):
    """``action_noise`` of SAC/TD3: ``{type: normal | ornstein_uhlenbeck, sigma: 0.1}``."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    type: Literal["normal", "ornstein_uhlenbeck"]
    sigma: Annotated[float, Field(strict=True, gt=0.0, allow_inf_nan=False)] = 0.1


NOISE_TYPES = ("normal", "ornstein_uhlenbeck")


class TrainSettings(BaseModel):
    """train.py's own keys (everything else in a block is an SB3 constructor argument)."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    total_timesteps: _int("env steps to train for, over all sub-envs",
                          "env steps", ge=1) = 1_000_000
    n_envs: _int("formations stepped together (one SB3VecEnv)", ge=1, le=4096) = 16
    policy: str = Field("MlpPolicy", strict=True, description="SB3 policy alias")
    norm_obs: _bool("VecNormalize the observations") = False
    norm_reward: _bool("VecNormalize the rewards (by the discounted return's std)") \
        = False
    clip_obs: _float("VecNormalize's clip of the normalised observations", gt=0.0) \
        = 10.0
    checkpoint_freq: _int("env steps between checkpoints", "env steps", ge=1) \
        = 100_000
    keep_checkpoints: _int("checkpoints kept (the oldest are deleted)", ge=1) = 3
    checkpoint_replay_buffer: _bool("also save SAC/TD3's replay buffer (large)") \
        = False
    n_eval_episodes: _int("held-out episodes of the evaluation after training", ge=1) \
        = 20
    eval_seed: _int("first seed of the held-out evaluation", ge=0) = 10_000
    val_freq: _int("env steps between validation points (0: no validation during "
                   "training)", "env steps", ge=0) = 0
    val_episodes: _int("episodes per validation point", ge=1) = 32
    val_seed: _int("first validation seed (all of them below the held-out 10000)",
                   ge=0) = 5_000
    save_best: _bool("with val_freq > 0: keep the model of the best validation point (success "
                     "rate, then return) as best_model.zip, and evaluate it beside the final "
                     "model") = False
    residual: Literal["none", "classical"] = Field(
        "none", description="none, or classical: the model's action is a residual on the "
                            "classical controller's")
    residual_scale: _float("scale of the residual action", gt=0.0, le=2.0) = 0.25
    device: str = Field("cpu", strict=True, description="torch device")
    env_overrides: dict[str, Any] = Field(default_factory=dict,
                                          description="scenario settings for every env of the "
                                                      "run (checked when the envs are made)")
    train_reward: dict[str, Any] = Field(
        default_factory=dict,
        description="reward-section keys (e.g. potential_budget, final_length_budget) for the "
                    "training envs only, on top of env_overrides: the validation points and "
                    "the held-out evaluation use the scenario's own reward, so the run's "
                    "returns stay comparable with the panel's")

    @field_validator("train_reward")
    @classmethod
    def _reward_keys(cls, v: dict[str, Any]) -> dict[str, Any]:
        allowed = list(RewardConfig.model_fields)
        for key in v:
            if key not in allowed:
                raise TrainConfigError(f"unknown key {key!r}; allowed: the "
                                       f"reward section's keys, {', '.join(allowed)}")
        return v


#: keys of train.py itself, with their defaults; every other key goes to the SB3 constructor
TRAIN_KEYS: dict[str, Any] = {k: (f.default_factory() if f.default_factory else f.default)
                              for k, f in TrainSettings.model_fields.items()}

#: bounds of SB3's arguments, from their meaning in SB3's docs (a discount in (0, 1], counts
#: >= 1, rates > 0); -1 is SB3's "every rollout" / "as many as steps" for the two that take it
SB3_BOUNDS: dict[str, dict[str, float]] = {
    "learning_rate": {"gt": 0.0}, "n_steps": {"ge": 1}, "batch_size": {"ge": 1},
    "n_epochs": {"ge": 1}, "gamma": {"gt": 0.0, "le": 1.0}, "gae_lambda": {"ge": 0.0, "le": 1.0},
    "clip_range": {"gt": 0.0}, "ent_coef": {"ge": 0.0}, "vf_coef": {"ge": 0.0},
    "max_grad_norm": {"gt": 0.0}, "sde_sample_freq": {"ge": -1}, "stats_window_size": {"ge": 1},
    "buffer_size": {"ge": 1}, "learning_starts": {"ge": 0}, "tau": {"gt": 0.0, "le": 1.0},
    "gradient_steps": {"ge": -1}, "target_update_interval": {"ge": 1},
    "policy_delay": {"ge": 1}, "target_policy_noise": {"ge": 0.0},
    "target_noise_clip": {"ge": 0.0},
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


_LIN = Annotated[str, Field(pattern=r"^lin_")]
_AUTO = Annotated[str, Field(pattern=r"^auto(_[0-9.eE+-]+)?$")]


def _either(number: Any, text: Any, before: Any = None) -> Any:
    """A number, else a string of the given form (tried in that order)."""
    tp = Annotated[Union[number, text], Field(union_mode="left_to_right")]  # noqa: UP007
    return tp if before is None else Annotated[tp, before]


def _sb3_field(key: str, default: Any) -> tuple[Any, Any]:
    """The pydantic type of one SB3 argument, from the type of SB3's default."""
    bounds = SB3_BOUNDS.get(key, {})
    if key == "policy_kwargs":
        return Optional[dict[str, Any]], None  # noqa: UP045 (checked by the model validator)
    if key == "action_noise":
        return Optional[NoiseSpec], None  # noqa: UP045
    if key == "train_freq":  # n, or [n, "step" | "episode"]
        n = Annotated[int, BeforeValidator(_integral, json_schema_input_type=int),
                      Field(strict=True, ge=1)]
        return Union[n, tuple[n, Literal["step", "episode"]]], default  # noqa: UP007
    if isinstance(default, bool):
        return _bool(), default
    if isinstance(default, int):
        return _int(**bounds), default
    if isinstance(default, float):
        tp = _float(**bounds)
        if key in SCHEDULE_KEYS:  # a number or "lin_<start>"
            tp = _either(tp, _LIN, BeforeValidator(_schedule))
        return tp, default
    if isinstance(default, str):  # ent_coef / target_entropy: "auto" (or "auto_0.1") or a number
        return _either(_float(**bounds), _AUTO), default
    if key == "clip_range_vf":  # null, a number or a schedule
        return Optional[_either(_float(gt=0.0), _LIN, BeforeValidator(_schedule))], default  # noqa: UP045
    return Optional[_float()], default  # noqa: UP045 (target_kl: null or a number)


def _check_policy_kwargs(self, info: ValidationInfo):
    """policy_kwargs against the policy's own constructor, and the validation seeds below the
    held-out ones (cross-field checks; the second only on a whole config, not on one block
    of it: context ``{"partial": True}``)."""
    kwargs = self.policy_kwargs or {}
    allowed = policy_keys(self.algo_name, self.policy)
    for key, v in kwargs.items():
        if key not in allowed:
            raise TrainConfigError(f"policy_kwargs: unknown key {key!r}; allowed keys of "
                                   f"policy_kwargs ({self.policy}): {', '.join(allowed)}")
        if key == "activation_fn" and v not in ACTIVATIONS:
            raise TrainConfigError(f"policy_kwargs.activation_fn = {v!r}: allowed "
                                   f"{', '.join(ACTIVATIONS)}")
    if not (info.context or {}).get("partial") and self.val_seed + self.val_episodes > 10_000:
        raise TrainConfigError(f"val_seed = {self.val_seed!r} with val_episodes = "
                               f"{self.val_episodes!r}: allowed val_seed 0 .. 10000 - "
                               "val_episodes (validation seeds stay below the held-out 10000+)")
    return self


@functools.cache
def train_model(algo: str) -> type[TrainSettings]:
    """The pydantic model of a complete training config for ``algo`` (frozen, extra keys
    forbidden): :class:`TrainSettings` plus SB3's constructor arguments."""
    if algo not in ALGOS:
        raise TrainConfigError(f"--algo = {algo!r}: allowed {', '.join(ALGOS)}")
    fields_ = {k: _sb3_field(k, d) for k, d in sb3_defaults(algo).items()}
    model = create_model(f"{algo.upper()}TrainConfig", __base__=TrainSettings,
                         __validators__={"_cross": model_validator(mode="after")(
                             _check_policy_kwargs)},
                         **fields_)
    model.algo_name = algo
    return model


class _Bounds:
    """pydantic's error context (``{"ge": 0}``) read like a constraint."""

    def __init__(self, ctx: Mapping):
        self.gt, self.ge, self.lt, self.le = (ctx.get(k) for k in ("gt", "ge", "lt", "le"))


def _bound_text(meta: list) -> str:
    parts = {}
    for m in meta:
        for name in ("gt", "ge", "lt", "le"):
            if getattr(m, name, None) is not None:
                parts[name] = getattr(m, name)
    lo = (f"> {parts['gt']:g}" if "gt" in parts else f">= {parts['ge']:g}" if "ge" in parts
          else None)
    hi = (f"< {parts['lt']:g}" if "lt" in parts else f"<= {parts['le']:g}" if "le" in parts
          else None)
    return " and ".join(x for x in (lo, hi) if x)


#: what the keys with several forms take, for the wrong-type message
_EXPECTED = {"train_freq": "an integer or [n, 'step' | 'episode']",
             "learning_rate": "a number, lin_<start> or lin_<start>_from_<fraction>",
             "clip_range": "a number, lin_<start> or lin_<start>_from_<fraction>",
             "clip_range_vf": "null, a number, lin_<start> or lin_<start>_from_<fraction>",
             "ent_coef": "a number, 'auto' or 'auto_<initial value>'",
             "target_entropy": "a number or 'auto'"}


def _train_error(exc: ValidationError, model: type[TrainSettings], where: str
                 ) -> TrainConfigError:
    """pydantic's first error, as today's messages: where, key, value, what is allowed."""
    err = exc.errors()[0]
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, TrainConfigError):  # a cross-field check: complete but for `where`
        return TrainConfigError(f"{where}: {cause}")
    loc = tuple(err["loc"])
    key = str(loc[0]) if loc else ""
    at = ".".join(str(p) for p in loc if not str(p).startswith(("function-", "lax-", "str",
                                                               "float", "int", "tuple")))
    value = err.get("input")
    kind = err["type"]
    allowed = list(model.model_fields)
    if kind == "extra_forbidden" and key in REMOVED_KEYS:
        return TrainConfigError(removed_key_message(key, where))
    if kind == "extra_forbidden":
        close = difflib.get_close_matches(key, allowed, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        return TrainConfigError(f"unknown key {key!r} in {where}{hint}; allowed keys: "
                                f"{', '.join(allowed)}")
    info = model.model_fields.get(key)
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal",
                "finite_number") and info is not None:
        integer = info.annotation is int
        bound = _bound_text(info.metadata) or _bound_text([_Bounds(err.get("ctx") or {})]) \
            or err["msg"]
        return TrainConfigError(f"{where}: {at} = {value!r}: allowed "
                                f"{'an integer' if integer else 'a number'} {bound}")
    if kind == "literal_error":
        choices = typing.get_args(info.annotation) if info is not None and key == at else ()
        allowed_text = ", ".join(choices) if choices else err["ctx"]["expected"]
        return TrainConfigError(f"{where}: {at} = {value!r}: allowed {allowed_text}")
    if kind == "value_error" and cause is not None:
        return TrainConfigError(f"{where}: {at} = {value!r}: {cause}")
    if kind == "missing":  # a key of a nested mapping (action_noise: {type: ..., sigma: ...})
        return TrainConfigError(f"{where}: {at} is missing")
    if key in _EXPECTED:  # the keys that take more than one form
        return TrainConfigError(f"{where}: {at} = {value!r} has the wrong type: expected "
                                f"{_EXPECTED[key]}")
    expected = {"int_type": "an integer", "int_from_float": "an integer",
                "int_parsing": "an integer", "float_type": "a number",
                "bool_type": "true or false", "dict_type": "a mapping",
                "string_type": "a string"}.get(kind)
    if expected is None and info is not None and info.annotation is int:
        expected = "an integer"
    return TrainConfigError(f"{where}: {at} = {value!r} has the wrong type: expected "
                            f"{expected or err['msg']}")


def validate_block(block: Mapping, algo: str, where: str) -> dict[str, Any]:
    """Check the keys and value types of one training-config block; returns the keys it sets,
    validated by the algorithm's model (:func:`train_model`), as plain values."""
    if not isinstance(block, Mapping):
        raise TrainConfigError(f"{where} must be a mapping of settings, got {block!r}")
    model = train_model(algo)
    try:
        checked = model.model_validate(dict(block), context={"partial": True})
    except ValidationError as exc:
        raise _train_error(exc, model, where) from None
    return {k: _plain(v) for k, v in checked.model_dump(include=set(block)).items()}


def _plain(v: Any) -> Any:
    """Tuples as lists (as YAML writes them), recursively."""
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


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
    from tether_gym.registration import GOAL_SCENARIOS

    allowed = ["default"] + [short_name(i) for i in (*SCENARIOS, *GOAL_SCENARIOS)]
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


def train_config_path(config: str | None, algo: str, env_id: str | None = None) -> Path:
    """``--config``: a file, else a shipped config by name (``ppo_residual`` or
    ``ppo_residual.yaml``); without it the shipped ``<algo>_v2.yaml`` for a ``-v2`` id where
    one exists (``ppo_v2``, ``sac_v2``), else ``<algo>.yaml``."""
    if config is None:
        v2 = CONFIG_DIR / f"{algo}_v2.yaml"
        if env_id is not None and env_id.endswith("-v2") and v2.is_file():
            return v2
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
    config_path = train_config_path(args.config, args.algo, env_id)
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
    merged = validate_config(merged, args.algo, _display_path(config_path))
    _refuse_residual_on_env_actions(merged, env_id)
    config_file = _display_path(config_path)
    return {"algo": args.algo, "scenario": env_id, "seed": args.seed,
            "config_file": config_file, **merged}


def _refuse_residual_on_env_actions(merged: Mapping[str, Any], env_id: str) -> None:
    """A scenario whose env shapes its actions (``reel_command: target`` or ``thrust_frame:
    tether_line``) takes no residual on the classical controller's rate commands."""
    if merged.get("residual", "none") == "none":
        return
    from tether_gym.envs import ConfigError, load_scenario
    from tether_gym.registration import resolve_scenario

    try:
        cfg = load_scenario(resolve_scenario(env_id)[1], **merged.get("env_overrides", {}))
    except (ConfigError, ValueError):  # reported where the env is built, with its context
        return
    act = cfg.actuators
    if act.reel_command in ("target", "schedule") or act.thrust_frame == "tether_line":
        raise TrainConfigError(
            f"residual = {merged['residual']!r} on {env_id}: its env shapes these actions "
            f"itself (actuators.reel_command = {act.reel_command!r}, thrust_frame = "
            f"{act.thrust_frame!r}); allowed residual = 'none'")


def validate_config(merged: Mapping[str, Any], algo: str, where: str) -> dict[str, Any]:
    """A whole training config (every key), validated with the cross-field checks; plain
    values, ``policy_kwargs`` a mapping (``{}`` for none)."""
    model = train_model(algo)
    try:
        checked = model.model_validate(dict(merged))
    except ValidationError as exc:
        raise _train_error(exc, model, where) from None
    out = {k: _plain(v) for k, v in checked.model_dump().items()}
    out["policy_kwargs"] = out.get("policy_kwargs") or {}
    return out


def sb3_kwargs(cfg: Mapping[str, Any], n_actions: int) -> dict[str, Any]:
    """The resolved config's SB3 constructor arguments, as Python objects."""
    kwargs = {k: copy.deepcopy(cfg[k]) for k in sb3_defaults(cfg["algo"]) if k in cfg}
    pk = kwargs.get("policy_kwargs") or {}
    if "activation_fn" in pk:
        pk["activation_fn"] = ACTIVATIONS[pk["activation_fn"]]
    kwargs["policy_kwargs"] = pk or None
    for key in (*SCHEDULE_KEYS, "clip_range_vf"):  # "lin_<start>": start -> 0 over the run
        if isinstance(kwargs.get(key), str) and kwargs[key].startswith("lin_"):
            kwargs[key] = schedule(kwargs[key])
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    noise = kwargs.get("action_noise")
    if noise is not None:
        cls = NormalActionNoise if noise["type"] == "normal" else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = cls(mean=np.zeros(n_actions),
                                     sigma=noise["sigma"] * np.ones(n_actions))
    return kwargs




def schema_path(algo: str) -> Path:
    """Where :func:`json_schema` of ``algo`` is kept (a test keeps the files current)."""
    return CONFIG_DIR / f"{algo}.schema.json"


def json_schema(algo: str) -> str:
    """JSON Schema (draft 2020-12) of a training YAML for ``algo``, from its model: a mapping
    of blocks (``default`` and the scenarios' short names), each any subset of the settings.

    The policy_kwargs keys and the validation-seed range are cross-field rules that the
    schema does not express; :func:`resolve_train_config` checks them.
    """
    from tether_gym.envs import SCENARIOS

    block = train_model(algo).model_json_schema(mode="validation")
    defs = block.pop("$defs", {})
    defs["block"] = block
    from tether_gym.registration import GOAL_SCENARIOS

    blocks = ["default"] + [short_name(i) for i in (*SCENARIOS, *GOAL_SCENARIOS)]
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": f"tether-gym training config ({algo})",
        "type": "object",
        "additionalProperties": False,
        "properties": {name: {"anyOf": [{"$ref": "#/$defs/block"}, {"type": "null"}]}
                       for name in blocks},
        "$defs": defs,
    }
    return json.dumps(schema, indent=1, sort_keys=True) + "\n"
