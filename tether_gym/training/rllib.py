"""The RLlib backend of ``python train.py --backend rllib``: PPO on Ray.

Needs the optional extra, ``pip install -e ".[ray]"`` (Ray pins gymnasium 1.2.2; the package
supports it).  Same scenario, seed, output and resume conventions as the SB3 path:

    python train.py --backend rllib --scenario HaloRetrieval --seed 0 --out runs
    python train.py --backend rllib --address ray://head:10001 ...   # a cluster
    python train.py --resume runs/HaloRetrieval__rllib_ppo__0__<stamp>

The run directory ``<Task>__rllib_ppo__<seed>__<stamp>`` holds ``config.yaml`` (the resolved
settings), ``checkpoint/`` (RLlib's ``Algorithm.save``, replaced whole at every save: written
beside it and renamed), ``logs/progress.csv`` (one row per iteration), ``model.json`` (written
last: the run is finished), and the same ``evaluation.md``/``.csv`` and ``episode.rrd`` as an SB3
run, from the same evaluator, so both backends' agents share one table.

Env runners build the env from ``"tether_gym:TetherGym/<Task>-v1"`` (the package is imported in
every runner, which registers the ids) with ``gym_env_vectorize_mode="vector_entry_point"``:
each runner steps the project's own vector env (``TetherFormationVectorEnv``), not gymnasium's
sync wrapper.
"""

from __future__ import annotations

import datetime as dt
import os
import shutil
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from tether_gym.agents.base import Policy
from tether_gym.envs import ConfigError, load_scenario
from tether_gym.io import atomic_write_json, atomic_write_text, atomic_write_yaml
from tether_gym.overrides import parse_assignment
from tether_gym.registration import resolve_env_id, resolve_scenario, short_name
from tether_gym.resources import train_config_dir
from tether_gym.training.config import _float, _int, _train_error

__all__ = ["RLLIB_KEYS", "RLlibPolicy", "ray_available", "train_rllib"]

class RLlibSettings(BaseModel):
    """The settings of an RLlib run (configs/train/rllib_ppo.yaml, ``--set``): frozen, extra
    keys forbidden, bounded like their SB3 counterparts (:mod:`tether_gym.training.config`)."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    total_timesteps: _int("env steps to train for", "env steps", ge=1) = 3_000_000
    num_env_runners: _int("env runners; a trial reserves 1 + runners CPUs", ge=0) = 1
    num_envs_per_env_runner: _int("one project vector env of this many formations per "
                                  "runner", ge=1) = 16
    num_cpus_per_env_runner: _float("CPUs Ray reserves per runner", ge=0.0) = 1.0
    train_batch_size_per_learner: _int("16 x 512, as the SB3 PPO config", ge=1) = 8192
    minibatch_size: _int("SGD minibatch", ge=1) = 256
    num_epochs: _int("SGD epochs per batch", ge=1) = 10
    lr: _float("Adam step size", gt=0.0) = 3e-4
    gamma: _float("discount", gt=0.0, le=1.0) = 0.995
    lambda_: _float("GAE lambda", ge=0.0, le=1.0) = 0.95
    clip_param: _float("PPO clip range", gt=0.0) = 0.2
    entropy_coeff: _float("entropy bonus", ge=0.0) = 0.005
    vf_loss_coeff: _float("value-loss weight", ge=0.0) = 0.5
    grad_clip: _float("global gradient-norm clip", gt=0.0) = 0.5
    fcnet_hiddens: list[Annotated[int, Field(strict=True, ge=1)]] = Field(
        default_factory=lambda: [64, 64], min_length=1, description="hidden layer sizes")
    checkpoint_every: _int("iterations between checkpoints", ge=1) = 10
    n_eval_episodes: _int("held-out episodes of the evaluation after training", ge=1) \
        = 100
    eval_seed: _int("first seed of the held-out evaluation", ge=0) = 10_000
    env_overrides: dict[str, Any] = Field(default_factory=dict,
                                          description="scenario settings for every env")
    ray_num_cpus: Optional[_int("local Ray only: logical CPUs (null: Ray's count)",  # noqa
                                ge=1)] = None


#: The settings of an RLlib run and their defaults.
RLLIB_KEYS: dict[str, Any] = RLlibSettings().model_dump()
ALGO = "rllib_ppo"


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
        from ray.rllib.algorithms.ppo import PPOConfig  # noqa: F401
    except ImportError:
        return False
    return True


def _require_ray():
    if not ray_available():
        raise ConfigError('--backend rllib needs Ray: pip install -e ".[ray]" (it pins '
                          "gymnasium 1.2.2, which tether-gym supports)")


def resolve_config(scenario: str, config: str | None, sets: list[str],
                   overrides: list[str]) -> dict[str, Any]:
    """The run's settings: RLLIB_KEYS <- the YAML's ``default`` <- its scenario block <-
    ``--set`` <- ``--env-override``; unknown keys are errors naming the allowed ones."""
    path = Path(config) if config else train_config_dir() / "rllib_ppo.yaml"
    if not path.is_file() and config and (train_config_dir() / f"{config}.yaml").is_file():
        path = train_config_dir() / f"{config}.yaml"
    data = yaml.safe_load(path.read_text()) or {}
    cfg = dict(RLLIB_KEYS)
    for block in ("default", short_name(resolve_env_id(scenario))):
        body = data.get(block) or {}
        bad = sorted(set(body) - set(RLLIB_KEYS))
        if bad:
            raise ConfigError(f"{path}: {block}: unknown RLlib setting(s) {', '.join(bad)}; "
                              f"allowed: {', '.join(RLLIB_KEYS)}")
        cfg.update(body)
    for item in sets:
        key, value = parse_assignment(item, "--set")
        if key not in RLLIB_KEYS:
            raise ConfigError(f"--set {key}: unknown RLlib setting; allowed: "
                              f"{', '.join(RLLIB_KEYS)}")
        cfg[key] = value
    env_over = dict(cfg.get("env_overrides") or {})
    for item in overrides:
        key, value = parse_assignment(item, "--env-override")
        env_over[key] = value
    cfg["env_overrides"] = env_over
    load_scenario(resolve_scenario(scenario)[1], **env_over)  # validate the overrides now
    try:
        cfg = RLlibSettings.model_validate(cfg).model_dump()
    except ValidationError as exc:
        raise ConfigError(str(_train_error(exc, RLlibSettings, str(path)))) from None
    return cfg


class RLlibPolicy(Policy):
    """An RLlib RLModule as a tether-gym :class:`~tether_gym.agents.base.Policy`: the mean
    action (deterministic) or a sample, clipped to the action box."""

    def __init__(self, cfg, module):
        super().__init__(cfg)
        self.module = module

    @classmethod
    def from_checkpoint(cls, checkpoint: Path, scenario_config) -> RLlibPolicy:
        from ray.rllib.core.rl_module.rl_module import RLModule

        path = Path(checkpoint) / "learner_group" / "learner" / "rl_module" / "default_policy"
        return cls(scenario_config, RLModule.from_checkpoint(str(path)))

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        import torch

        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.as_tensor(
                np.asarray(obs, dtype=np.float32))})
            dist = self.module.get_inference_action_dist_cls().from_logits(
                out["action_dist_inputs"])
            if deterministic:
                dist = dist.to_deterministic()
            action = dist.sample().cpu().numpy()
        return np.clip(action.astype(np.float64), -1.0, 1.0)


def _ppo_config(cfg: Mapping[str, Any], env_id: str, seed: int):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    return (PPOConfig()
            .environment(f"tether_gym:{env_id}", env_config=dict(cfg["env_overrides"]))
            .env_runners(num_env_runners=cfg["num_env_runners"],
                         num_envs_per_env_runner=cfg["num_envs_per_env_runner"],
                         num_cpus_per_env_runner=cfg["num_cpus_per_env_runner"],
                         gym_env_vectorize_mode="vector_entry_point")
            .learners(num_learners=0)
            .training(train_batch_size_per_learner=cfg["train_batch_size_per_learner"],
                      minibatch_size=cfg["minibatch_size"], num_epochs=cfg["num_epochs"],
                      lr=cfg["lr"], gamma=cfg["gamma"], lambda_=cfg["lambda_"],
                      clip_param=cfg["clip_param"], entropy_coeff=cfg["entropy_coeff"],
                      vf_loss_coeff=cfg["vf_loss_coeff"], grad_clip=cfg["grad_clip"])
            .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=list(cfg["fcnet_hiddens"])))
            .debugging(seed=int(seed)))


def _save(algo, run_dir: Path) -> Path:
    """Algorithm.save into checkpoint/ atomically: a new directory, then swapped in."""
    final = run_dir / "checkpoint"
    tmp = run_dir / f".checkpoint.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    algo.save(str(tmp.resolve()))
    old = run_dir / ".checkpoint.old"
    shutil.rmtree(old, ignore_errors=True)
    if final.exists():
        final.rename(old)
    tmp.rename(final)
    shutil.rmtree(old, ignore_errors=True)
    return final


def _steps(result: Mapping[str, Any]) -> int:
    runners = result.get("env_runners", {})
    return int(runners.get("num_env_steps_sampled_lifetime", 0) or 0)


def train_rllib(args) -> Path:
    """Train (or resume) one RLlib PPO run; returns its directory (see the module docstring)."""
    if getattr(args, "algo", "ppo") != "ppo":
        raise ConfigError(f"--algo = {args.algo!r}: --backend rllib trains PPO only (allowed "
                          "ppo)")
    if getattr(args, "residual", None) not in (None, "none"):
        raise ConfigError(f"--residual = {args.residual!r}: the RLlib backend trains from "
                          "scratch only (allowed none)")
    _require_ray()
    import ray
    import torch
    from ray.rllib.algorithms.algorithm import Algorithm

    from tether_gym.training.evaluation import evaluate_and_record

    torch.set_num_threads(1)
    if args.resume is not None:
        run_dir = Path(args.resume)
        saved = yaml.safe_load((run_dir / "config.yaml").read_text()) \
            if (run_dir / "config.yaml").is_file() else None
        if not (isinstance(saved, dict) and saved.get("train", {}).get("algo") == ALGO):
            raise ConfigError(f"--resume {run_dir}: not an RLlib run directory (config.yaml "
                              f"with train.algo = {ALGO!r})")
        cfg = saved["train"]
        if args.total_timesteps is not None:
            cfg["total_timesteps"] = int(args.total_timesteps)
            atomic_write_yaml(run_dir / "config.yaml", {**saved, "train": cfg})
    else:
        env_id = resolve_env_id(args.scenario)
        cfg = resolve_config(args.scenario, args.config, args.set, args.env_override)
        if args.total_timesteps is not None:
            cfg["total_timesteps"] = int(args.total_timesteps)
        cfg.update(algo=ALGO, scenario=env_id, seed=int(args.seed), residual="none",
                   backend="rllib")
        stamp = f"{dt.datetime.now():%Y%m%d-%H%M%S}"
        run_dir = Path(args.out) / f"{short_name(env_id)}__{ALGO}__{args.seed}__{stamp}"
        run_dir.mkdir(parents=True, exist_ok=False)
        scenario_cfg = load_scenario(resolve_scenario(env_id)[1], **cfg["env_overrides"])
        atomic_write_yaml(run_dir / "config.yaml", {"train": cfg,
                                                    "scenario": scenario_cfg.to_dict()})
    env_id = cfg["scenario"]
    started = not ray.is_initialized()
    if started:
        init = {"include_dashboard": False, "log_to_driver": False,
                "ignore_reinit_error": True}
        if getattr(args, "address", None):
            init["address"] = args.address
        elif cfg.get("ray_num_cpus"):
            init["num_cpus"] = int(cfg["ray_num_cpus"])
        ray.init(**init)
    t0 = time.perf_counter()
    rows = []
    progress = run_dir / "logs" / "progress.csv"
    try:
        if (run_dir / "checkpoint").is_dir():
            algo = Algorithm.from_checkpoint(str((run_dir / "checkpoint").resolve()))
            if progress.is_file():
                lines = progress.read_text().splitlines()
                rows = [dict(zip(lines[0].split(","), line.split(","), strict=True))
                        for line in lines[1:]]
        else:
            algo = _ppo_config(cfg, env_id, cfg["seed"]).build_algo()
        steps = int(rows[-1]["num_env_steps"]) if rows else 0
        iteration = len(rows)
        while steps < cfg["total_timesteps"]:
            result = algo.train()
            iteration += 1
            steps = _steps(result)
            ret = result.get("env_runners", {}).get("episode_return_mean", float("nan"))
            rows.append({"iteration": iteration, "num_env_steps": steps,
                         "episode_return_mean": ret,
                         "time_s": round(time.perf_counter() - t0, 1)})
            header = "iteration,num_env_steps,episode_return_mean,time_s"
            body = [",".join(str(r[k]) for k in header.split(",")) for r in rows]
            atomic_write_text(progress, "\n".join([header, *body]) + "\n")
            print(f"iteration {iteration}: {steps} env steps, episode return {ret}", flush=True)
            if iteration % cfg["checkpoint_every"] == 0:
                _save(algo, run_dir)
        checkpoint = _save(algo, run_dir)
        module = algo.get_module()
        algo.stop()
    finally:
        if started:
            ray.shutdown()
    atomic_write_json(run_dir / "model.json", {
        "algo": ALGO, "backend": "rllib", "scenario": env_id, "seed": cfg["seed"],
        "num_timesteps": steps, "total_timesteps": cfg["total_timesteps"],
        "checkpoint": checkpoint.name, "train_seconds": round(time.perf_counter() - t0, 1),
        "created": dt.datetime.now().isoformat(timespec="seconds")})
    scenario_cfg = load_scenario(resolve_scenario(env_id)[1], **cfg["env_overrides"])
    policy = RLlibPolicy(scenario_cfg, module)
    evaluate_and_record(run_dir, cfg, scenario_cfg, policy)
    print(f"done: {run_dir}")
    return run_dir
