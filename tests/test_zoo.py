"""``hyperparams/ppo.yml``: one PPO recipe for every task, in RL Baselines3 Zoo's format.

The file is what a user passes to ``python -m rl_zoo3.train --gym-packages tether_gym``; the
zoo reads it with ``yaml.safe_load`` and takes the entry of the env id, else ``default``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from tether_gym.registration import PREVIEW_SCENARIOS

REPO = Path(__file__).resolve().parents[1]
RECIPE = REPO / "hyperparams" / "ppo.yml"


def test_one_shared_block_at_most_two_keys_per_task():
    """Every v2 task has its entry, and an entry differs from the default in at most
    ``n_timesteps`` and one other key; every id the file names is registered."""
    recipe = yaml.safe_load(RECIPE.read_text())
    default = recipe["default"]
    tasks = {k: v for k, v in recipe.items() if k != "default"}
    assert set(tasks) >= set(PREVIEW_SCENARIOS) - {"TetherGymPreview/HaloStationkeepingSRP-v2"}
    for env_id, block in tasks.items():
        assert env_id in gym.registry, env_id
        changed = {k for k in set(block) | set(default) if block.get(k) != default.get(k)}
        assert len(changed - {"n_timesteps"}) <= 1, (env_id, changed)
    # a model acts on gym.make(id) as PPO.load returns it: no observation statistics
    assert "norm_obs=False" in default["normalize"].replace(" ", "")


@pytest.mark.slow
def test_the_zoo_trains_from_the_recipe_and_the_model_loads_the_standard_way(tmp_path):
    """``rl_zoo3.train`` on a preview id with the recipe (one rollout, 8192 steps), then
    ``PPO.load(zip)`` acting on ``gym.make(id)`` for a whole episode, with nothing else."""
    pytest.importorskip("rl_zoo3")  # in the test extra; the skip names a broken install
    env_id = "TetherGymPreview/HaloRetrieval-v2"
    proc = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", env_id,
         "--gym-packages", "tether_gym", "--conf-file", str(RECIPE), "-n", "8192",
         "--seed", "0", "-f", str(tmp_path), "--eval-freq", "-1", "--vec-env", "dummy",
         "--device", "cpu"],
        capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    zips = sorted(tmp_path.rglob(f"{env_id.replace('/', '-')}.zip"))  # the zoo's file name
    assert zips, sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))
    from stable_baselines3 import PPO

    model = PPO.load(zips[0], device="cpu")
    assert model.num_timesteps >= 8192
    env = gym.make(env_id)
    obs, _ = env.reset(seed=10_000)
    for _ in range(1000):
        action, _ = model.predict(obs, deterministic=True)
        assert env.action_space.contains(action)
        obs, reward, terminated, truncated, _ = env.step(action)
        assert np.isfinite(reward)
        if terminated or truncated:
            break
    assert truncated or terminated


TQC_RECIPE = REPO / "hyperparams" / "tqc.yml"


def test_the_tqc_recipe_is_one_block_for_every_task():
    """hyperparams/tqc.yml: every v2 task's entry is the default itself (one budget for all,
    about the PPO recipe's 30 minutes), the reward normalised and the observation not."""
    recipe = yaml.safe_load(TQC_RECIPE.read_text())
    default = recipe["default"]
    tasks = {k: v for k, v in recipe.items() if k != "default"}
    assert set(tasks) >= set(PREVIEW_SCENARIOS) - {"TetherGymPreview/HaloStationkeepingSRP-v2"}
    for env_id, block in tasks.items():
        assert env_id in gym.registry, env_id
        assert block == default, env_id
    assert "norm_obs=False" in default["normalize"].replace(" ", "")


@pytest.mark.slow
def test_the_zoo_trains_tqc_from_its_recipe_and_the_model_loads(tmp_path):
    """``rl_zoo3.train --algo tqc`` with hyperparams/tqc.yml for 1,200 steps past a start of
    1,000 (``learning_starts`` overridden by ``--hyperparams``, the zoo's own flag), then
    ``TQC.load(zip)`` acts on ``gym.make(id)``."""
    pytest.importorskip("rl_zoo3")
    pytest.importorskip("sb3_contrib")
    env_id = "TetherGymPreview/HaloStationkeeping-v2"
    proc = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "tqc", "--env", env_id,
         "--gym-packages", "tether_gym", "--conf-file", str(TQC_RECIPE), "-n", "2200",
         "--seed", "0", "-f", str(tmp_path), "--eval-freq", "-1", "--vec-env", "dummy",
         "--device", "cpu", "--hyperparams", "learning_starts:1000"],
        capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    zips = sorted(tmp_path.rglob(f"{env_id.replace('/', '-')}.zip"))
    assert zips
    from sb3_contrib import TQC

    model = TQC.load(zips[0], device="cpu")
    assert model.num_timesteps >= 2200
    env = gym.make(env_id)
    obs, _ = env.reset(seed=10_000)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
