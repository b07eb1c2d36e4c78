"""Training callbacks: atomic checkpoints (model, VecNormalize statistics, json) and the
validation curve (the deterministic policy on validation seeds, ``logs/validation.csv``).
"""

from __future__ import annotations

import datetime as dt
import json
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.callbacks import BaseCallback

from tether_gym.agents.base import resolve_scenario
from tether_gym.agents.evaluate import run_policy_batch
from tether_gym.agents.sb3_policy import SB3Policy
from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.io import atomic_path, atomic_write_json, atomic_write_text
from tether_gym.training.env import make_base_policy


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
        path = save_model_files(self.model, self.directory, f"model_{n}_steps",
                                self.policy_meta, self.save_replay_buffer)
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


def save_model_files(model, directory: Path, stem: str, policy_meta: Mapping[str, Any],
                     save_replay_buffer: bool = False, **extra: Any) -> Path:
    """``<stem>.zip``, ``<stem>.vecnormalize.pkl`` (if the env is normalised) and
    ``<stem>.json`` (the policy sidecar: ``policy_meta``, ``num_timesteps``, the file names,
    ``extra``), each written to a temporary name and renamed, the json last: a json exists only
    for a complete set.  Returns the json's path."""
    directory = Path(directory)
    n = model.num_timesteps
    meta: dict[str, Any] = {**policy_meta, "num_timesteps": n, "model": f"{stem}.zip",
                            "vecnormalize": None, "replay_buffer": None, **extra,
                            "created": dt.datetime.now().isoformat(timespec="seconds")}
    with atomic_path(directory / f"{stem}.zip") as tmp:
        model.save(tmp)
    vecnorm = model.get_vec_normalize_env()
    if vecnorm is not None:
        meta["vecnormalize"] = f"{stem}.vecnormalize.pkl"
        with atomic_path(directory / meta["vecnormalize"]) as tmp:
            vecnorm.save(tmp)
    if save_replay_buffer and hasattr(model, "replay_buffer"):
        meta["replay_buffer"] = "replay_buffer.pkl"  # only the latest: it is large
        with atomic_path(directory / meta["replay_buffer"]) as tmp:
            model.save_replay_buffer(tmp)
    return atomic_write_json(directory / f"{stem}.json", meta)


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
    rewritten atomically each time): the learning curves of ``tether_gym/training/benchmark.py``.

    With ``best_dir``, the model of the best row so far after 0 steps (highest success rate,
    then highest mean return; the earlier one on a tie; rows of an interrupted session count)
    is kept there as ``best_model.zip``
    with its statistics and sidecar json (:func:`save_model_files`, ``validation`` = its row):
    model selection on the validation seeds, as rl-baselines3-zoo's ``best_model``.
    """

    COLUMNS = ("num_timesteps", "time_s", "success_rate", "return_mean", "return_std",
               "ep_len_mean", "slack_rate", "failures")

    def __init__(self, path: Path, freq: int, episodes: int, seed: int, scenario: str,
                 overrides: Mapping[str, Any], residual: str, residual_scale: float,
                 rows: Sequence[dict] = (), time_offset: float = 0.0,
                 best_dir: Path | None = None, policy_meta: Mapping[str, Any] | None = None):
        super().__init__()
        self.best_dir = None if best_dir is None else Path(best_dir)
        self.policy_meta = dict(policy_meta or {})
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
        vecnorm = self.model.get_vec_normalize_env()
        stats = {}
        if vecnorm is not None and vecnorm.norm_obs:
            stats = dict(obs_mean=vecnorm.obs_rms.mean.copy(), obs_var=vecnorm.obs_rms.var.copy(),
                         epsilon=vecnorm.epsilon, clip_obs=vecnorm.clip_obs)
        if self.residual == "classical" and self._base is None:
            self._base = make_base_policy(self._env().config)
        return SB3Policy(self.model, base=self._base, residual_scale=self.residual_scale,
                         cfg=self._env().config, **stats)

    def _env(self):
        if self._venv is None:
            _, scenario = resolve_scenario(self.scenario)
            self._venv = TetherFormationVectorEnv(
                self.episodes, scenario=scenario, autoreset_mode=AutoresetMode.DISABLED,
                **self.overrides)
        return self._venv

    def _kept_best(self) -> tuple[float, float] | None:
        path = None if self.best_dir is None else self.best_dir / f"{BEST_STEM}.json"
        if path is None or not path.is_file():
            return None
        try:
            return _score(json.loads(path.read_text())["validation"])
        except (OSError, ValueError, KeyError):
            return None

    def evaluate(self) -> dict[str, Any]:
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
        # candidates: the trained models (not the untrained row at 0 steps), and the kept
        # best model, whose row a resumed session may have dropped with the steps past its
        # checkpoint (a later row must beat it, not only the rows kept)
        scores = [_score(r) for r in self.rows if r["num_timesteps"] > 0]
        kept = self._kept_best()
        best = max(scores + ([kept] if kept is not None else []), default=None)
        self.rows.append(row)
        if self.best_dir is not None and row["num_timesteps"] > 0 \
                and (best is None or _score(row) > best):
            save_model_files(self.model, self.best_dir, BEST_STEM, self.policy_meta,
                             validation={k: row[k] for k in self.COLUMNS})
        self.seconds += time.perf_counter() - t0
        lines = [",".join(self.COLUMNS)]
        lines += [",".join(str(r[c]) for c in self.COLUMNS) for r in self.rows]
        atomic_write_text(self.path, "\n".join(lines) + "\n")
        for key in ("success_rate", "return_mean", "return_std", "slack_rate"):
            self.logger.record(f"val/{key}", row[key])
        self.logger.record("val/time_s", time.perf_counter() - t0)
        if self.verbose:
            print(f"validation at {row['num_timesteps']}: success {row['success_rate']:.0%}")
        return row


#: the file stem of the best validation model in a run directory
BEST_STEM = "best_model"


def _score(row: Mapping[str, Any]) -> tuple[float, float]:
    return (float(row["success_rate"]), float(row["return_mean"]))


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


