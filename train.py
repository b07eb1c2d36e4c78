"""Train a Stable-Baselines3 agent on a tether-gym scenario.

    python train.py                        # PPO from scratch on HaloRetrieval (ppo.yaml)
    python train.py --algo sac --scenario HaloRetrieval --seed 3
    python train.py --total-timesteps 4096 --set n_steps=128 --env-override horizon_days=20
    python train.py --config configs/train/ppo_residual.yaml --scenario HaloDeployment
    python train.py --resume runs/HaloRetrieval__ppo__0__20250101-120000

It reads top to bottom: arguments -> training config (YAML block of the scenario, then flags) ->
env (SB3VecEnv over the native batch, optional classical residual, VecNormalize) -> model ->
learn with atomic checkpoints -> save -> evaluate against the baselines -> record one episode.

A run writes ``<out>/<scenario>__<algo>__<seed>__<YYYYmmdd-HHMMSS>/``:

- ``config.yaml``: the resolved training config (``train``) and scenario config (``scenario``);
- ``model.zip``, ``model.vecnormalize.pkl`` (when VecNormalize is used), ``model.json``;
- ``logs/``: SB3's csv log (and tensorboard events when tensorboard is installed);
- ``checkpoints/``: the last few checkpoints (model, VecNormalize statistics, a json);
- ``evaluation.md``, ``evaluation.csv``: the trained model against the baselines
  (when ``agents.evaluate`` is importable);
- ``episode.rrd``: a rerun recording of one evaluation episode of the trained model.

Every file is written to a temporary name and renamed, so an interrupted run keeps all it saved;
``--resume RUN_DIR`` continues it from its last checkpoint.
"""

from __future__ import annotations

import argparse
import ast
import copy
import datetime as dt
import difflib
import importlib.util
import inspect
import json
import signal
import sys
import textwrap
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import stable_baselines3
import torch
import yaml
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from tether_gym.envs import ConfigError
from tether_gym.envs.sb3 import SB3VecEnv
from tether_gym.io import atomic_path, atomic_write_json, atomic_write_text, atomic_write_yaml
from tether_gym.replay import record_episode, resolve_env_id, short_name

REPO = Path(__file__).resolve().parent
CONFIG_DIR = REPO / "configs" / "train"
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}
RESIDUALS = ("none", "classical")


#: keys of a resolved training config that describe the run rather than a setting
_RUN_KEYS = ("algo", "scenario", "seed", "config_file")


class TrainConfigError(ValueError):
    """A bad flag or training-config value (the message names it and what is allowed)."""


# ------------------------------------------------------------------------------------------
# Arguments
# ------------------------------------------------------------------------------------------
@dataclass
class Args:
    algo: str = "ppo"
    """the SB3 algorithm: ppo, sac or td3"""
    scenario: str = "HaloRetrieval"
    """the env: a short name (HaloDeployment, HaloRetrieval, HaloStationkeeping,
    L2StaticReconfiguration, Formation), its id (TetherGym/HaloDeployment-v1) or scenario name"""
    config: str | None = None
    """training YAML keyed by scenario (default: configs/train/<algo>.yaml)"""
    total_timesteps: int | None = None
    """env steps to train for, over all sub-envs (default: from the training YAML)"""
    n_envs: int | None = None
    """number of formations stepped together (default: from the training YAML)"""
    seed: int = 0
    """seed of torch, numpy, the envs and the model"""
    out: str = "runs"
    """parent directory of the run directory"""
    resume: str | None = None
    """a run directory to continue from its last checkpoint, with the settings it was started
    with (only --total-timesteps may change: the run's new total)"""
    residual: str | None = None
    """none, or classical: the model's action is a residual, scaled by residual_scale, on the
    classical controller's (default: from the training YAML)"""
    set: list[str] = field(default_factory=list)
    """training-config overrides KEY=VALUE (YAML values; dotted keys reach into mappings:
    policy_kwargs.net_arch=[32,32]); repeatable"""
    env_override: list[str] = field(default_factory=list)
    """scenario-config overrides KEY=VALUE for every env of the run (horizon_days=20);
    repeatable"""
    progress_bar: bool = True
    """show SB3's progress bar (needs tqdm and rich)"""


def _field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of a dataclass (CleanRL style), for ``--help``."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body
    docs = {}
    for node, nxt in zip(body, body[1:], strict=False):
        if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr) \
                and isinstance(nxt.value, ast.Constant) and isinstance(nxt.value.value, str):
            docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs


def _positive_int(flag: str):
    def parse(text: str) -> int:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not (value == value and value.is_integer() and value >= 1):
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: allowed a positive integer")
        return int(value)
    return parse


def _key_value(flag: str):
    def parse(text: str) -> str:
        if "=" not in text or not text.split("=", 1)[0].strip():
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected KEY=VALUE")
        return text
    return parse


def parse_args(argv: Sequence[str] | None = None) -> Args:
    docs = _field_docs(Args)
    defaults = Args()
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    # every default is None here, so that --resume can tell which flags were given
    p.add_argument("--algo", choices=sorted(ALGOS), help=f"{docs['algo']} (default ppo)")
    p.add_argument("--scenario", metavar="NAME", help=f"{docs['scenario']} (default "
                                                      f"{defaults.scenario})")
    p.add_argument("--config", metavar="YAML", help=docs["config"])
    p.add_argument("--total-timesteps", type=_positive_int("--total-timesteps"), metavar="N",
                   help=docs["total_timesteps"])
    p.add_argument("--n-envs", type=_positive_int("--n-envs"), metavar="N", help=docs["n_envs"])
    p.add_argument("--seed", type=int, help=f"{docs['seed']} (default 0)")
    p.add_argument("--out", metavar="DIR", help=f"{docs['out']} (default {defaults.out})")
    p.add_argument("--resume", metavar="RUN_DIR", help=docs["resume"])
    p.add_argument("--residual", choices=RESIDUALS, help=docs["residual"])
    p.add_argument("--set", action="append", type=_key_value("--set"), metavar="KEY=VALUE",
                   help=docs["set"])
    p.add_argument("--env-override", action="append", type=_key_value("--env-override"),
                   metavar="KEY=VALUE", help=docs["env_override"])
    p.add_argument("--no-progress-bar", dest="progress_bar", action="store_false",
                   help="do not show the progress bar")
    ns = p.parse_args(argv)
    given = {k: v for k, v in vars(ns).items() if v is not None}
    if ns.resume is not None:
        extra = sorted(k for k in given
                       if k not in ("resume", "total_timesteps", "progress_bar"))
        if extra:
            flags = ", ".join("--" + k.replace("_", "-") for k in extra)
            p.error(f"--resume continues RUN_DIR with the settings in RUN_DIR/config.yaml; "
                    f"{flags} cannot be given with it (allowed with --resume: "
                    "--total-timesteps, --no-progress-bar)")
    return Args(**given)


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


def _check_value(where: str, key: str, value: Any, default: Any) -> Any:
    """Type-check one value against the type of its default."""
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
    key, raw = text.split("=", 1)
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise TrainConfigError(f"{flag} {text!r}: the value is not valid YAML: {exc}") from exc
    return key.strip().split("."), value


def _assign(target: dict, path: list[str], value: Any) -> None:
    for part in path[:-1]:
        node = target.get(part)
        if not isinstance(node, dict):
            node = {}
            target[part] = node
        target = node
    target[path[-1]] = value


def resolve_train_config(args: Args, env_id: str) -> dict[str, Any]:
    """Defaults <- ``default`` block <- scenario block <- flags; validated and complete."""
    config_path = Path(args.config) if args.config else CONFIG_DIR / f"{args.algo}.yaml"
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
    try:
        config_file = str(config_path.resolve().relative_to(REPO))
    except ValueError:
        config_file = str(config_path.resolve())
    return {"algo": args.algo, "scenario": env_id, "seed": args.seed,
            "config_file": config_file, **merged}


def sb3_kwargs(cfg: Mapping[str, Any], n_actions: int) -> dict[str, Any]:
    """The resolved config's SB3 constructor arguments, as Python objects."""
    kwargs = {k: copy.deepcopy(cfg[k]) for k in sb3_defaults(cfg["algo"]) if k in cfg}
    pk = kwargs.get("policy_kwargs") or {}
    if "activation_fn" in pk:
        pk["activation_fn"] = ACTIVATIONS[pk["activation_fn"]]
    kwargs["policy_kwargs"] = pk or None
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    noise = kwargs.get("action_noise")
    if noise is not None:
        cls = NormalActionNoise if noise["type"] == "normal" else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = cls(mean=np.zeros(n_actions),
                                     sigma=noise["sigma"] * np.ones(n_actions))
    return kwargs


# ------------------------------------------------------------------------------------------
# Env: SB3VecEnv over the native batch -> optional classical residual -> VecNormalize
# ------------------------------------------------------------------------------------------
def make_base_policy(scenario_config):
    """The classical controller the residual corrects (as ``agents.sb3_policy`` rebuilds it)."""
    try:
        from agents.classical import ClassicalController
    except ImportError as exc:
        raise TrainConfigError(f"residual = 'classical' needs agents.classical."
                               f"ClassicalController, which cannot be imported: {exc}") from exc
    return ClassicalController(scenario_config)


def make_env(cfg: Mapping[str, Any], seed: int) -> tuple[VecEnv, SB3VecEnv]:
    """The (wrapped) training env and the SB3VecEnv under it."""
    try:
        base = SB3VecEnv(cfg["scenario"], cfg["n_envs"], **cfg["env_overrides"])
    except ConfigError as exc:
        raise TrainConfigError(f"env_overrides / --env-override: {exc}") from exc
    base.seed(seed)
    venv: VecEnv = base
    if cfg["residual"] == "classical":
        try:
            from agents.residual import ResidualVecEnv
        except ImportError as exc:
            raise TrainConfigError(f"residual = 'classical' needs agents.residual."
                                   f"ResidualVecEnv, which cannot be imported: {exc}") from exc
        venv = ResidualVecEnv(venv, make_base_policy(base.config), cfg["residual_scale"])
    return venv, base


def wrap_normalize(venv: VecEnv, cfg: Mapping[str, Any]) -> VecEnv:
    if not (cfg["norm_obs"] or cfg["norm_reward"]):
        return venv
    return VecNormalize(venv, norm_obs=cfg["norm_obs"], norm_reward=cfg["norm_reward"],
                        clip_obs=cfg["clip_obs"], gamma=cfg["gamma"])


# ------------------------------------------------------------------------------------------
# Checkpoints: model + VecNormalize statistics + json, each written atomically
# ------------------------------------------------------------------------------------------
class AtomicCheckpointCallback(BaseCallback):
    """Save a checkpoint every ``freq`` env steps into ``directory``; keep the last ``keep``.

    A checkpoint is ``model_<n>_steps.zip``, ``model_<n>_steps.vecnormalize.pkl`` (if the env
    is normalised) and ``model_<n>_steps.json`` (``{"num_timesteps": n, ...}`` plus
    ``policy_meta``), written in that order, each to a temporary name then renamed: a json
    exists only for a complete checkpoint.  With ``policy_meta`` (algo, scenario, residual,
    residual_scale, ...) the json is also the sidecar :class:`agents.sb3_policy.SB3Policy`
    reads, so a checkpoint of a residual run loads as the residual policy it is.
    """

    def __init__(self, directory: Path, freq: int, keep: int = 3,
                 save_replay_buffer: bool = False, policy_meta: dict[str, Any] | None = None):
        super().__init__()
        self.policy_meta = dict(policy_meta or {})
        self.directory = Path(directory)
        self.freq = int(freq)
        self.keep = int(keep)
        self.save_replay_buffer = save_replay_buffer
        self.last_saved = -1

    def _on_training_start(self) -> None:
        self._index = self.model.num_timesteps // self.freq

    def _on_step(self) -> bool:
        if self.num_timesteps // self.freq > self._index:
            self._index = self.num_timesteps // self.freq
            self.save()
        return True

    def save(self) -> Path:
        n = self.model.num_timesteps
        stem = f"model_{n}_steps"
        meta: dict[str, Any] = {**self.policy_meta, "num_timesteps": n,
                                "model": f"{stem}.zip", "vecnormalize": None,
                                "replay_buffer": None,
                                "created": dt.datetime.now().isoformat(timespec="seconds")}
        with atomic_path(self.directory / f"{stem}.zip") as tmp:
            self.model.save(tmp)
        vecnorm = self.model.get_vec_normalize_env()
        if vecnorm is not None:
            meta["vecnormalize"] = f"{stem}.vecnormalize.pkl"
            with atomic_path(self.directory / meta["vecnormalize"]) as tmp:
                vecnorm.save(tmp)
        if self.save_replay_buffer and hasattr(self.model, "replay_buffer"):
            meta["replay_buffer"] = "replay_buffer.pkl"  # only the latest: it is large
            with atomic_path(self.directory / meta["replay_buffer"]) as tmp:
                self.model.save_replay_buffer(tmp)
        path = atomic_write_json(self.directory / f"{stem}.json", meta)
        self.last_saved = n
        self._prune()
        if self.verbose:
            print(f"checkpoint: {path}")
        return path

    def _prune(self) -> None:
        for meta_path, meta in list_checkpoints(self.directory)[:-self.keep]:
            meta_path.unlink()  # first, so that a half-deleted checkpoint is never "complete"
            for key in ("model", "vecnormalize"):
                if meta.get(key):
                    (self.directory / meta[key]).unlink(missing_ok=True)


def list_checkpoints(directory: Path) -> list[tuple[Path, dict]]:
    """Complete checkpoints in ``directory``, oldest first: (json path, its content)."""
    found = []
    for path in Path(directory).glob("model_*_steps.json"):
        try:
            meta = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        if (Path(directory) / meta.get("model", "")).is_file():
            found.append((path, meta))
    return sorted(found, key=lambda item: item[1]["num_timesteps"])


class ValidationCallback(BaseCallback):
    """Every ``freq`` env steps, the deterministic policy's success on validation seeds.

    The evaluation runs once the update that follows the crossing is done (at the start of
    the next rollout), so a row's weights are those trained on its ``num_timesteps`` steps;
    training ends with one more row, the saved model's.

    ``episodes`` episodes, seeds ``seed`` .. ``seed + episodes - 1`` (the validation range,
    never the held-out 10000+ of the README), are run in one batch with the model's current
    weights and VecNormalize statistics; ``val/success_rate``, ``val/return_mean`` and
    ``val/return_std`` go to SB3's logger, and every row is appended to ``path`` (a CSV
    rewritten atomically each time): the learning curves of ``agents/benchmark.py``.
    """

    COLUMNS = ("num_timesteps", "time_s", "success_rate", "return_mean", "return_std",
               "ep_len_mean", "slack_rate", "failures")

    def __init__(self, path: Path, freq: int, episodes: int, seed: int, scenario: str,
                 overrides: Mapping[str, Any], residual: str, residual_scale: float,
                 rows: Sequence[dict] = (), time_offset: float = 0.0):
        super().__init__()
        self.path = Path(path)
        self.freq = int(freq)
        self.episodes = int(episodes)
        self.seed = int(seed)
        self.scenario = scenario
        self.overrides = dict(overrides)
        self.residual = residual
        self.residual_scale = float(residual_scale)
        self.rows = [dict(r) for r in rows]
        self.time_offset = float(time_offset)
        self._venv = None
        self._base = None
        #: wall time spent validating in this session [s]
        self.seconds = 0.0

    def _on_training_start(self) -> None:
        n = self.model.num_timesteps
        self._t0 = time.perf_counter()
        self._index = n // self.freq
        last = self.rows[-1]["num_timesteps"] if self.rows else -1
        # a new run: the untrained policy; a resumed one: the checkpoint's, if the interrupted
        # session crossed a validation point without evaluating it
        self._pending = last < 0 or (last < n and last // self.freq < self._index)

    def _on_step(self) -> bool:
        if self.num_timesteps // self.freq > self._index:
            self._index = self.num_timesteps // self.freq
            self._pending = True  # evaluated once this rollout's update is done
        return True

    def _on_rollout_start(self) -> None:
        if self._pending:
            self.evaluate()

    def _on_training_end(self) -> None:
        last = self.rows[-1]["num_timesteps"] if self.rows else -1
        if self._pending or last < self.model.num_timesteps:
            self.evaluate()  # the last row is the saved model's
        if self._venv is not None:
            self._venv.close()
            self._venv = None

    def _policy(self):
        from agents.sb3_policy import SB3Policy

        vecnorm = self.model.get_vec_normalize_env()
        stats = {}
        if vecnorm is not None and vecnorm.norm_obs:
            stats = dict(obs_mean=vecnorm.obs_rms.mean.copy(), obs_var=vecnorm.obs_rms.var.copy(),
                         epsilon=vecnorm.epsilon, clip_obs=vecnorm.clip_obs)
        if self.residual == "classical" and self._base is None:
            self._base = make_base_policy(self._env().config)
        return SB3Policy(self.model, base=self._base, residual_scale=self.residual_scale,
                         **stats)

    def _env(self):
        if self._venv is None:
            from gymnasium.vector import AutoresetMode

            from agents.base import resolve_scenario
            from tether_gym.envs.vector_env import TetherFormationVectorEnv

            _, scenario = resolve_scenario(self.scenario)
            self._venv = TetherFormationVectorEnv(
                self.episodes, scenario=scenario, autoreset_mode=AutoresetMode.DISABLED,
                **self.overrides)
        return self._venv

    def evaluate(self) -> dict[str, Any]:
        from agents.evaluate import run_policy_batch

        t0 = time.perf_counter()
        result = run_policy_batch(self._policy(), self._env(), self.seed)
        returns = result.values("episode_return")
        row = {"num_timesteps": int(self.model.num_timesteps),
               "time_s": round(self.time_offset + time.perf_counter() - self._t0, 1),
               "success_rate": float(result.success_rate),
               "return_mean": float(np.mean(returns)), "return_std": float(np.std(returns)),
               "ep_len_mean": float(np.mean(result.values("steps"))),
               "slack_rate": float(np.mean([e.end_reason == "slack_tether"
                                            for e in result.episodes])),
               "failures": ";".join(f"{k.replace(',', ' ')}:{v}" for k, v in
                                    result.failure_counts.most_common())}
        self._pending = False
        self.seconds += time.perf_counter() - t0
        self.rows.append(row)
        lines = [",".join(self.COLUMNS)]
        lines += [",".join(str(r[c]) for c in self.COLUMNS) for r in self.rows]
        atomic_write_text(self.path, "\n".join(lines) + "\n")
        for key in ("success_rate", "return_mean", "return_std", "slack_rate"):
            self.logger.record(f"val/{key}", row[key])
        self.logger.record("val/time_s", time.perf_counter() - t0)
        if self.verbose:
            print(f"validation at {row['num_timesteps']}: success {row['success_rate']:.0%}")
        return row


def read_validation_csv(path: Path) -> list[dict[str, Any]]:
    """The rows a :class:`ValidationCallback` wrote (empty if there is no file)."""
    if not Path(path).is_file():
        return []
    lines = Path(path).read_text().splitlines()
    head = lines[0].split(",")
    rows = []
    for line in lines[1:]:
        values = dict(zip(head, line.split(","), strict=True))
        rows.append({k: (int(v) if k == "num_timesteps" else v if k == "failures"
                         else float(v)) for k, v in values.items()})
    return rows


# ------------------------------------------------------------------------------------------
# Evaluation and replay of the trained model
# ------------------------------------------------------------------------------------------
class _NormalizedModelPolicy:
    """``predict`` of a model trained on VecNormalize'd observations, on raw observations.

    Used for the replay only when ``agents.sb3_policy`` cannot be imported."""

    def __init__(self, model: BaseAlgorithm, vecnorm: VecNormalize | None):
        self.model = model
        self.vecnorm = vecnorm

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        if self.vecnorm is not None:
            observation = self.vecnorm.normalize_obs(observation)
        return self.model.predict(observation, state, episode_start, deterministic)


def load_trained_policy(run_dir: Path):
    """``agents.sb3_policy.SB3Policy`` of the run's model.zip, or None if not importable."""
    try:
        from agents.sb3_policy import SB3Policy
    except ImportError as exc:
        print(f"note: agents.sb3_policy is not importable ({exc})")
        return None
    return SB3Policy.load(run_dir / "model.zip")


def evaluate_run(run_dir: Path, cfg: Mapping[str, Any], scenario_config,
                 trained_policy) -> bool:
    """evaluation.md and evaluation.csv: the trained model against the baselines."""
    try:
        from agents.evaluate import evaluate, make_policy
    except ImportError as exc:
        print(f"skipping the evaluation: agents.evaluate is not importable ({exc})")
        return False
    if trained_policy is None:
        print("skipping the evaluation: no policy of the trained model (agents.sb3_policy)")
        return False
    from agents.evaluate import PAPER_LAW

    name = cfg["algo"] if cfg["residual"] == "none" else f"{cfg['algo']}+{cfg['residual']}"
    policies = {name: trained_policy}
    law = PAPER_LAW.get(short_name(cfg["scenario"]), "exponential")
    for baseline in dict.fromkeys(("zero", "random", law, "classical")):
        try:
            policies[baseline] = make_policy(baseline, scenario_config)
        except (ImportError, ValueError) as exc:  # ValueError: make_policy's "not importable"
            print(f"evaluation without the {baseline!r} baseline: {exc}")
    print(f"evaluating {', '.join(policies)} on {cfg['n_eval_episodes']} held-out episodes "
          f"(seeds {cfg['eval_seed']}+) ...", flush=True)
    t0 = time.perf_counter()
    result = evaluate(policies, cfg["scenario"], n_episodes=cfg["n_eval_episodes"],
                      seed=cfg["eval_seed"], **cfg["env_overrides"],
                      progress=lambda line: print(f"  {line}", flush=True))
    print(f"evaluated in {time.perf_counter() - t0:.0f} s")
    # success first, then the mission's metrics, the return last
    markdown = result.to_markdown(mission=True)
    atomic_write_text(run_dir / "evaluation.md", markdown.rstrip("\n") + "\n")
    atomic_write_text(run_dir / "evaluation.csv", result.to_csv())
    print(markdown)
    return True


# ------------------------------------------------------------------------------------------
# Training
# ------------------------------------------------------------------------------------------
def _logger(run_dir: Path, resumed: bool):
    # SB3's csv writer truncates its file: a resumed session logs into a folder of its own
    folder = run_dir / "logs"
    if resumed:
        folder = folder / f"resume-{dt.datetime.now():%Y%m%d-%H%M%S}"
    formats = ["stdout", "csv"]
    if importlib.util.find_spec("tensorboard") is not None:
        formats.append("tensorboard")
    return configure(str(folder), formats)


def _progress_bar_available() -> bool:
    return all(importlib.util.find_spec(m) is not None for m in ("tqdm", "rich"))


def _new_run_dir(out: Path, env_id: str, algo: str, seed: int) -> Path:
    stamp = f"{dt.datetime.now():%Y%m%d-%H%M%S}"
    base = out / f"{short_name(env_id)}__{algo}__{seed}__{stamp}"
    run_dir, k = base, 1
    while run_dir.exists():  # two runs started within the same second
        run_dir, k = base.with_name(f"{base.name}-{k}"), k + 1
    run_dir.mkdir(parents=True)
    return run_dir


def _validate(args: Args) -> None:
    if args.algo not in ALGOS:
        raise TrainConfigError(f"--algo = {args.algo!r}: allowed {', '.join(ALGOS)}")
    if args.residual is not None and args.residual not in RESIDUALS:
        raise TrainConfigError(f"--residual = {args.residual!r}: allowed "
                               f"{', '.join(RESIDUALS)}")
    for flag in ("total_timesteps", "n_envs"):
        value = getattr(args, flag)
        if value is not None and not (isinstance(value, int) and value >= 1):
            raise TrainConfigError(f"--{flag.replace('_', '-')} = {value!r}: allowed a "
                                   "positive integer")


def train(args: Args, callbacks: Sequence[BaseCallback] = ()) -> Path:
    """Train (or resume) one run; returns its directory. ``callbacks`` run after the
    checkpoint callback (tests use them to interrupt a run)."""
    torch.set_num_threads(1)  # small MLPs on 2 cores: threads only add overhead

    # 1. the resolved training config, and the run directory
    if args.resume is not None:
        run_dir = Path(args.resume)
        config_path = run_dir / "config.yaml"
        if not config_path.is_file():
            raise TrainConfigError(f"--resume {args.resume}: no config.yaml there (not a run "
                                   "directory of train.py)")
        saved = yaml.safe_load(config_path.read_text())
        cfg = saved.get("train") if isinstance(saved, dict) else None
        if not isinstance(cfg, dict) or cfg.get("algo") not in ALGOS or "scenario" not in cfg:
            raise TrainConfigError(f"--resume {args.resume}: {config_path} has no valid "
                                   "'train' section (algo, scenario, ...)")
        settings = {k: v for k, v in cfg.items() if k not in _RUN_KEYS}
        cfg = {**cfg, **validate_block(settings, cfg["algo"], f"{config_path}: train")}
        if args.total_timesteps is not None and args.total_timesteps != cfg["total_timesteps"]:
            cfg["total_timesteps"] = args.total_timesteps
            atomic_write_yaml(config_path, {**saved, "train": cfg})
        checkpoints = list_checkpoints(run_dir / "checkpoints")
        if not checkpoints:
            raise TrainConfigError(f"--resume {args.resume}: no complete checkpoint in "
                                   f"{run_dir / 'checkpoints'}; start a new run instead")
        _, checkpoint = checkpoints[-1]
    else:
        _validate(args)
        try:
            env_id = resolve_env_id(args.scenario)
        except ValueError as exc:
            raise TrainConfigError(f"--scenario: {exc}") from exc
        cfg = resolve_train_config(args, env_id)
        checkpoint = None
    algo_cls = ALGOS[cfg["algo"]]
    done = checkpoint["num_timesteps"] if checkpoint else 0
    seed = cfg["seed"] + done  # a resumed session does not replay the first episodes

    # 2. seeding, env
    set_random_seed(seed)
    venv, base_env = make_env(cfg, seed)
    if args.resume is None:
        run_dir = _new_run_dir(Path(args.out), cfg["scenario"], cfg["algo"], cfg["seed"])
        atomic_write_yaml(run_dir / "config.yaml",
                          {"train": cfg, "scenario": base_env.config.to_dict()})
    print(f"run directory: {run_dir}")
    ckpt_dir = run_dir / "checkpoints"

    # 3. the model: new, or the last checkpoint
    if checkpoint is None:
        venv = wrap_normalize(venv, cfg)
        model = algo_cls(cfg["policy"], venv, seed=seed, verbose=1, device=cfg["device"],
                         **sb3_kwargs(cfg, base_env.action_space.shape[0]))
    else:
        if checkpoint.get("vecnormalize"):
            venv = VecNormalize.load(str(ckpt_dir / checkpoint["vecnormalize"]), venv)
            venv.training = True
        model = algo_cls.load(ckpt_dir / checkpoint["model"], env=venv, device=cfg["device"])
        model.set_random_seed(seed)
        if checkpoint.get("replay_buffer") and (ckpt_dir / checkpoint["replay_buffer"]).is_file():
            model.load_replay_buffer(ckpt_dir / checkpoint["replay_buffer"])
        print(f"resuming from {checkpoint['model']} at {model.num_timesteps} steps")
        if hasattr(model, "replay_buffer") and not checkpoint.get("replay_buffer"):
            print("note: the checkpoint has no replay buffer (checkpoint_replay_buffer: "
                  "false); training goes on from an empty one")
    model.set_logger(_logger(run_dir, resumed=checkpoint is not None))

    # 4. learn, with atomic checkpoints; an interrupt saves one more
    policy_meta = {
        "algo": cfg["algo"],
        "scenario": cfg["scenario"],
        "seed": cfg["seed"],
        "residual": None if cfg["residual"] == "none" else cfg["residual"],
        "residual_scale": cfg["residual_scale"],
        "overrides": cfg["env_overrides"],  # scenario settings on top of "scenario"
    }
    saver = AtomicCheckpointCallback(ckpt_dir, cfg["checkpoint_freq"], cfg["keep_checkpoints"],
                                     cfg["checkpoint_replay_buffer"], policy_meta)
    callbacks = list(callbacks)
    validation = cfg["val_freq"] > 0
    if validation:
        try:
            import agents.evaluate  # noqa: F401  (the validation runs the evaluator)
            import agents.sb3_policy  # noqa: F401
        except ImportError as exc:
            print(f"note: no validation curve (val_freq): {exc}")
            validation = False
    if validation:
        val_path = run_dir / "logs" / "validation.csv"
        rows = read_validation_csv(val_path)
        rows = [r for r in rows if r["num_timesteps"] <= model.num_timesteps]
        callbacks.insert(0, ValidationCallback(
            val_path, cfg["val_freq"], cfg["val_episodes"], cfg["val_seed"], cfg["scenario"],
            cfg["env_overrides"], cfg["residual"], cfg["residual_scale"], rows,
            time_offset=rows[-1]["time_s"] if rows else 0.0))
    progress = args.progress_bar and _progress_bar_available()
    if args.progress_bar and not progress:
        print("note: no progress bar (install tqdm and rich)")
    remaining = cfg["total_timesteps"] - model.num_timesteps
    t0 = time.perf_counter()
    if remaining > 0:
        try:
            model.learn(remaining, callback=[saver, *callbacks], progress_bar=progress,
                        reset_num_timesteps=checkpoint is None, tb_log_name=cfg["algo"])
        except KeyboardInterrupt:
            if model.num_timesteps > max(saver.last_saved, done):
                saver.save()
            print(f"\ninterrupted at {model.num_timesteps} steps; continue with\n"
                  f"  python train.py --resume {run_dir}")
            raise
    elapsed = time.perf_counter() - t0
    val_seconds = sum(getattr(cb, "seconds", 0.0) for cb in callbacks
                      if isinstance(cb, ValidationCallback))
    if model.num_timesteps > max(saver.last_saved, done):
        saver.save()  # the final model is the last checkpoint: a resume only finishes up
    trained = model.num_timesteps - done
    print(f"trained {trained} steps in {elapsed:.1f} s "
          f"({trained / max(elapsed, 1e-9):.0f} env-steps/s)")

    # 5. the final model, its normalisation statistics and metadata
    with atomic_path(run_dir / "model.zip") as tmp:
        model.save(tmp)
    vecnorm = model.get_vec_normalize_env()
    if vecnorm is not None:
        with atomic_path(run_dir / "model.vecnormalize.pkl") as tmp:
            vecnorm.save(tmp)
    atomic_write_json(run_dir / "model.json", {
        "algo": policy_meta["algo"],
        "scenario": policy_meta["scenario"],
        "seed": policy_meta["seed"],
        "total_timesteps": cfg["total_timesteps"],
        "num_timesteps": model.num_timesteps,
        "residual": policy_meta["residual"],
        "residual_scale": policy_meta["residual_scale"],
        "vecnormalize": "model.vecnormalize.pkl" if vecnorm is not None else None,
        "overrides": policy_meta["overrides"],
        "train_config": cfg,
        "sb3_version": stable_baselines3.__version__,
        # this session's wall time in model.learn, and the part of it spent on validation
        "train_seconds": round(elapsed, 1),
        "validation_seconds": round(val_seconds, 1),
        "resumed": checkpoint is not None,
        "created": dt.datetime.now().isoformat(timespec="seconds"),
    })
    scenario_config = base_env.config
    venv.close()

    # 6. evaluation against the baselines, and a recording of one evaluation episode
    policy = load_trained_policy(run_dir)
    evaluate_run(run_dir, cfg, scenario_config, policy)
    if policy is None and cfg["residual"] == "none":
        policy = _NormalizedModelPolicy(model, vecnorm)
    if policy is not None:
        summary = record_episode(policy, cfg["scenario"], run_dir / "episode.rrd",
                                 seed=cfg["eval_seed"], **cfg["env_overrides"])
        print(f"episode.rrd: {summary['steps']} steps, return {summary['return']:.2f}, "
              f"end: {summary['termination_reason']}")
    else:
        print("skipping episode.rrd: a residual model needs agents.sb3_policy to be replayed")
    print(f"done: {run_dir}")
    return run_dir


def _interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    signal.signal(signal.SIGTERM, _interrupt)  # `kill` saves a checkpoint too, as Ctrl-C does
    try:
        train(args)
    except (TrainConfigError, ConfigError) as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
