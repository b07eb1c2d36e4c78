"""Evaluation of a trained run: the held-out report against the baselines, the recording,
and re-evaluation after an env revision (both backends use it: ``training.run`` for SB3,
``training.rllib`` for RLlib)."""

from __future__ import annotations

import datetime as dt
import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from tether_gym.agents.evaluate import PAPER_LAW, evaluate, make_policy
from tether_gym.agents.sb3_policy import SB3Policy
from tether_gym.envs import ConfigError
from tether_gym.io import atomic_write_json, atomic_write_text
from tether_gym.replay import record_episode, short_name
from tether_gym.training.callbacks import BEST_STEM
from tether_gym.training.weights import require_weights, run_weight_names

__all__ = ["BEST_SUFFIX", "evaluate_and_record", "evaluate_run", "load_trained_policy",
           "reevaluate", "trained_label"]


# ------------------------------------------------------------------------------------------
# Evaluation and replay of the trained model
# ------------------------------------------------------------------------------------------
def load_trained_policy(run_dir: Path):
    """:class:`~tether_gym.agents.sb3_policy.SB3Policy` of the run's model.zip."""
    return SB3Policy.load(run_dir / "model.zip")


def best_validation_policy(run_dir: Path):
    """The run's best validation model (``best_model.zip``, ``save_best``), or None if it
    kept none or if it is the final model (the same weights: evaluated once, as the final)."""
    best, meta_path = run_dir / f"{BEST_STEM}.zip", run_dir / f"{BEST_STEM}.json"
    final_meta = run_dir / "model.json"
    if not (best.is_file() and meta_path.is_file()):
        return None
    steps = json.loads(meta_path.read_text())["num_timesteps"]
    if final_meta.is_file() and json.loads(final_meta.read_text())["num_timesteps"] == steps:
        return None
    return SB3Policy.load(best)


def trained_label(cfg: Mapping[str, Any]) -> str:
    """The final model's row in evaluation.csv (``ppo``, ``ppo+classical``); the best
    validation model's is this plus :data:`BEST_SUFFIX`."""
    return cfg["algo"] if cfg["residual"] == "none" else f"{cfg['algo']}+{cfg['residual']}"


#: label suffix of the best validation model (``best_model.zip``) in evaluation.csv
BEST_SUFFIX = "-best"


def evaluate_run(run_dir: Path, cfg: Mapping[str, Any], scenario_config,
                 trained_policy, best_policy=None) -> None:
    """evaluation.md and evaluation.csv: the trained model (and the best validation model,
    if given) against the baselines."""
    name = trained_label(cfg)
    policies = {name: trained_policy}
    if best_policy is not None:
        policies[name + BEST_SUFFIX] = best_policy
    law = PAPER_LAW.get(short_name(cfg["scenario"]), "exponential")
    for baseline in dict.fromkeys(("zero", "random", law, "classical")):
        try:
            policies[baseline] = make_policy(baseline, scenario_config)
        except ValueError as exc:  # a baseline that does not apply to the scenario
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


def evaluate_and_record(run_dir: Path, cfg: Mapping[str, Any], scenario_config,
                        policy=None) -> None:
    """The run's model (``policy``, default: its model.zip) and, if the run kept one, its
    best validation model (``best_model.zip``): evaluation.md/.csv against the baselines, and
    episode.rrd of the final model (the first held-out seed)."""
    if policy is None:
        policy = load_trained_policy(run_dir)
    evaluate_run(run_dir, cfg, scenario_config, policy, best_validation_policy(run_dir))
    summary = record_episode(policy, cfg["scenario"], run_dir / "episode.rrd",
                             seed=cfg["eval_seed"], **cfg["env_overrides"])
    print(f"episode.rrd: {summary['steps']} steps, return {summary['return']:.2f}, "
          f"end: {summary['termination_reason']}")


def reevaluate(run_dir: Path) -> None:
    """Evaluate a finished run's model again on the env as it is now (after an env revision):
    rewrite evaluation.md/.csv and episode.rrd, and record when in model.json
    (``"reevaluated"``).  The training config comes from the run's config.yaml; the scenario
    is the registered one with the run's ``env_overrides``, not the copy saved at training
    time.  Raises :class:`~tether_gym.training.weights.WeightsError` naming the weight files
    that are missing (git keeps none: restore them first)."""
    from tether_gym.envs import load_scenario
    from tether_gym.registration import resolve_scenario

    run_dir = Path(run_dir)
    meta_path = run_dir / "model.json"
    config_path = run_dir / "config.yaml"
    if not (meta_path.is_file() and config_path.is_file()):
        raise ConfigError(f"{run_dir}: not a finished train.py run (it needs model.json and "
                          "config.yaml)")
    names = run_weight_names(run_dir)
    if (run_dir / f"{BEST_STEM}.json").is_file():
        names += run_weight_names(run_dir, BEST_STEM)
    require_weights(run_dir, names)
    cfg = yaml.safe_load(config_path.read_text())["train"]
    scenario_config = load_scenario(resolve_scenario(cfg["scenario"])[1],
                                   **cfg["env_overrides"])
    evaluate_and_record(run_dir, cfg, scenario_config)
    meta = json.loads(meta_path.read_text())
    meta["reevaluated"] = dt.datetime.now().isoformat(timespec="seconds")
    atomic_write_json(meta_path, meta)
