"""One training run: config -> env -> model -> learn with checkpoints -> save -> evaluate -> record.

    python train.py                        # PPO from scratch on HaloStationkeeping-v2 (ppo_v2.yaml)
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
``--resume RUN_DIR`` continues it from its last checkpoi"""

from __future__ import annotations

import datetime as dt
import importlib.util
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import stable_baselines3
import torch
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecNormalize

from tether_gym.envs import ConfigError
from tether_gym.io import atomic_path, atomic_write_json, atomic_write_yaml
from tether_gym.replay import resolve_env_id, short_name
from tether_gym.training.args import Args, parse_args
from tether_gym.training.callbacks import (
    AtomicCheckpointCallback,
    ValidationCallback,
    list_checkpoints,
    read_validation_csv,
)
from tether_gym.training.config import (
    _RUN_KEYS,
    ALGOS,
    RESIDUALS,
    TrainConfigError,
    drop_removed_keys,
    resolve_train_config,
    sb3_kwargs,
    validate_config,
)
from tether_gym.training.env import make_env, wrap_normalize
from tether_gym.training.evaluation import (  # noqa: F401  (evaluate_run, reevaluate: re-exported)
    evaluate_and_record,
    evaluate_run,
    load_trained_policy,
    reevaluate,
)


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
    name = short_name(env_id)
    if not env_id.startswith("TetherGym/"):  # a preview id: its version in the name
        name = env_id.rsplit("/", 1)[-1]
    base = out / f"{name}__{algo}__{seed}__{stamp}"
    out.mkdir(parents=True, exist_ok=True)
    run_dir, k = base, 1
    while True:  # two runs (e.g. parallel Tune trials) started within the same second
        try:
            run_dir.mkdir()  # atomic: exactly one process creates each name
            return run_dir
        except FileExistsError:
            run_dir, k = base.with_name(f"{base.name}-{k}"), k + 1


def _is_rllib_run(run_dir: str | None) -> bool:
    if run_dir is None or not (Path(run_dir) / "config.yaml").is_file():
        return False
    saved = yaml.safe_load((Path(run_dir) / "config.yaml").read_text())
    return isinstance(saved, dict) and (saved.get("train") or {}).get("backend") == "rllib"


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
    if args.backend == "rllib" or _is_rllib_run(args.resume):
        from tether_gym.training.rllib import train_rllib

        return train_rllib(args)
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
        settings = drop_removed_keys({k: v for k, v in cfg.items() if k not in _RUN_KEYS},
                                     f"{config_path}: train")
        # validated whole: settings added since the run started take their defaults, and
        # the removed action-map keys of a run trained before go (drop_removed_keys)
        cfg = {**{k: cfg[k] for k in _RUN_KEYS if k in cfg},
               **validate_config(settings, cfg["algo"], f"{config_path}: train")}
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
    if cfg["val_freq"] > 0:
        val_path = run_dir / "logs" / "validation.csv"
        rows = read_validation_csv(val_path)
        rows = [r for r in rows if r["num_timesteps"] <= model.num_timesteps]
        callbacks.insert(0, ValidationCallback(
            val_path, cfg["val_freq"], cfg["val_episodes"], cfg["val_seed"], cfg["scenario"],
            cfg["env_overrides"], cfg["residual"], cfg["residual_scale"], rows,
            time_offset=rows[-1]["time_s"] if rows else 0.0,
            best_dir=run_dir if cfg["save_best"] else None, policy_meta=policy_meta))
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
    evaluate_and_record(run_dir, cfg, scenario_config)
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

