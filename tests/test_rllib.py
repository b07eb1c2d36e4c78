"""The RLlib backend (issue 15): ``python train.py --backend rllib``.

The Ray tests need the ``[ray]`` extra (Ray pins gymnasium 1.2.2), so they are marked ``ray``
and run by CI in their own virtual environment (``.ci/run``); without Ray they are skipped and
the error path is tested instead."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from tether_gym.envs import ConfigError, load_scenario
from tether_gym.training import parse_args, train
from tether_gym.training import rllib as rl

needs_ray = pytest.mark.skipif(not rl.ray_available(),
                               reason='the [ray] extra is not installed: pip install -e ".[ray]"')


@pytest.mark.skipif(rl.ray_available(), reason="Ray is installed here")
def test_rllib_backend_without_ray_names_the_extra(tmp_path):
    args = parse_args(["--backend", "rllib", "--out", str(tmp_path)])
    with pytest.raises(ConfigError, match=r'pip install -e "\.\[ray\]"'):
        train(args)


def test_rllib_backend_refuses_what_it_does_not_train(tmp_path):
    with pytest.raises(ConfigError, match="PPO only"):
        train(parse_args(["--backend", "rllib", "--algo", "sac", "--out", str(tmp_path)]))
    with pytest.raises(ConfigError, match="from scratch only"):
        train(parse_args(["--backend", "rllib", "--residual", "classical",
                          "--out", str(tmp_path)]))


def test_rllib_settings_are_validated():
    with pytest.raises(ConfigError, match="unknown RLlib setting"):
        rl.resolve_config("HaloRetrieval", None, ["num_env_runner=2"], [])
    with pytest.raises(ConfigError, match="num_epochs = 0"):
        rl.resolve_config("HaloRetrieval", None, ["num_epochs=0"], [])
    cfg = rl.resolve_config("HaloRetrieval", None, ["lr=1e-4"], ["horizon_days=20"])
    assert cfg["lr"] == 1e-4 and cfg["env_overrides"] == {"horizon_days": 20}
    assert cfg["train_batch_size_per_learner"] == 8192  # the shipped rllib_ppo.yaml
    for task in ("HaloStationkeeping", "HaloDeployment", "HaloRetrieval",
                 "L2StaticReconfiguration"):
        assert 0.99 <= rl.resolve_config(task, None, [], [])["gamma"] <= 0.995


@pytest.mark.ray
@needs_ray
def test_rllib_ppo_trains_checkpoints_restores_and_predicts(tmp_path):
    """Two iterations with two env runners on a local Ray, 20-day episodes so that some end
    within the 320-step batches: an episode return, a checkpoint, the shared evaluation."""
    args = parse_args([
        "--backend", "rllib", "--scenario", "HaloRetrieval", "--seed", "0",
        "--out", str(tmp_path), "--total-timesteps", "640",
        "--set", "num_env_runners=2", "--set", "num_envs_per_env_runner=4",
        "--set", "num_cpus_per_env_runner=1", "--set", "ray_num_cpus=3",
        "--set", "train_batch_size_per_learner=320", "--set", "minibatch_size=64",
        "--set", "num_epochs=2", "--set", "n_eval_episodes=2",
        "--env-override", "horizon_days=20"])
    run = train(args)
    rows = list(csv.DictReader((run / "logs" / "progress.csv").open()))
    assert [int(r["iteration"]) for r in rows] == [1, 2]
    assert int(rows[-1]["num_env_steps"]) >= 640
    assert math.isfinite(float(rows[-1]["episode_return_mean"]))
    assert (run / "checkpoint").is_dir() and (run / "model.json").is_file()
    table = list(csv.DictReader((run / "evaluation.csv").open()))
    assert {"rllib_ppo", "classical"} <= {r["policy"] for r in table}
    assert (run / "episode.rrd").stat().st_size > 0
    cfg = load_scenario("halo_retrieval", horizon_days=20)
    policy = rl.RLlibPolicy.from_checkpoint(run / "checkpoint", cfg)
    obs = np.zeros((3, policy.obs_size))
    a1, _ = policy.predict(obs, deterministic=True)
    a2, _ = policy.predict(obs, deterministic=True)
    assert a1.shape == (3, 5) and np.array_equal(a1, a2) and np.all(np.abs(a1) <= 1.0)
    # --resume continues from the checkpoint to the new total, the same conventions as SB3
    again = train(parse_args(["--resume", str(run), "--total-timesteps", "960",
                              "--no-progress-bar"]))
    assert again == run
    rows = list(csv.DictReader((run / "logs" / "progress.csv").open()))
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3]
    assert int(rows[-1]["num_env_steps"]) >= 960 > int(rows[1]["num_env_steps"])
    meta = json.loads((run / "model.json").read_text())
    assert meta["num_timesteps"] == int(rows[-1]["num_env_steps"])
    assert meta["total_timesteps"] == 960
