"""Loading an SB3 model with its VecNormalize statistics and sidecar JSON."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from tether_gym.agents.evaluate import evaluate, make_policy
from tether_gym.agents.sb3_policy import SB3Policy, sidecar_paths
from tether_gym.envs import load_scenario
from tether_gym.envs.sb3 import SB3VecEnv

ENV_ID = "TetherGym/HaloStationkeeping-v1"


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A PPO trained for 64 steps on 2 sub-envs behind VecNormalize, saved with its stats."""
    d = tmp_path_factory.mktemp("ppo")
    venv = VecNormalize(SB3VecEnv(ENV_ID, 2, horizon_days=3.0))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0,
                device="cpu", policy_kwargs={"net_arch": [16]})
    model.learn(64)
    model.save(d / "model.zip")
    venv.save(str(d / "model.vecnormalize.pkl"))
    raw = np.stack([venv.get_original_obs()[0], venv.get_original_obs()[1]])
    return d, model, venv, raw


def test_load_reproduces_the_models_prediction_on_normalised_observations(trained):
    d, model, venv, raw = trained
    policy = SB3Policy.load(d / "model.zip")
    assert isinstance(policy.model, PPO) and policy.obs_mean is not None
    rng = np.random.default_rng(0)
    obs = np.concatenate([raw, raw + rng.normal(0, 0.1, raw.shape).astype(np.float32)])
    expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    got, state = policy.predict(obs)
    assert state is None
    np.testing.assert_array_equal(got, expected)
    assert got.dtype == np.float32 and np.all(np.abs(got) <= 1.0)
    single, _ = policy.predict(obs[0])  # (torch's batched matmul may round differently)
    expected_single, _ = model.predict(venv.normalize_obs(obs[0]), deterministic=True)
    assert single.shape == (5,)
    np.testing.assert_array_equal(single, expected_single)
    np.testing.assert_array_equal(policy.normalize(obs), venv.normalize_obs(obs))


def test_sidecars_algo_json_and_directory_stats(trained, tmp_path):
    d, model, venv, raw = trained
    shutil.copy(d / "model.zip", tmp_path / "agent.zip")
    # no statistics: the raw observation goes to the model
    bare = SB3Policy.load(tmp_path / "agent.zip")
    assert bare.obs_mean is None
    np.testing.assert_array_equal(bare.predict(raw)[0], model.predict(raw, deterministic=True)[0])
    # vecnormalize.pkl in the directory, and the algorithm named by the JSON
    shutil.copy(d / "model.vecnormalize.pkl", tmp_path / "vecnormalize.pkl")
    (tmp_path / "agent.json").write_text(json.dumps({"algo": "ppo", "scenario": ENV_ID,
                                                     "residual": None}))
    meta, stats = sidecar_paths(tmp_path / "agent.zip")
    assert meta.name == "agent.json" and stats.name == "vecnormalize.pkl"
    policy = SB3Policy.load(tmp_path / "agent.zip")
    assert policy.metadata["scenario"] == ENV_ID
    np.testing.assert_array_equal(policy.predict(raw)[0],
                                  model.predict(venv.normalize_obs(raw), deterministic=True)[0])
    (tmp_path / "agent.json").write_text(json.dumps({"algo": "A2C"}))
    with pytest.raises(ValueError, match="unknown algorithm 'A2C'.*PPO, SAC, TD3"):
        SB3Policy.load(tmp_path / "agent.zip")


@pytest.mark.parametrize("field, value", [("action_frame", "project"), ("reel_action", "paced"),
                                          ("reel_frame", "modes")])
def test_a_sidecar_naming_a_removed_action_map_is_refused(trained, tmp_path, field, value):
    """An old model trained through an agent-side action map (removed: the v2 tasks shape
    their actions in the env) is refused with an error naming the field, not loaded to act
    wrongly; the fields at their "no map" values (every sidecar trained before the removal
    records them) or null load as before."""
    d, model, venv, raw = trained
    shutil.copy(d / "model.zip", tmp_path / "old.zip")
    plain = {"algo": "ppo", "scenario": ENV_ID, "residual": None, "action_frame": "env",
             "reel_action": "rate", "reel_frame": "tether", "reel_delta_scale": 1.0,
             "reel_in_pace": None}
    (tmp_path / "old.json").write_text(json.dumps(plain))
    np.testing.assert_array_equal(SB3Policy.load(tmp_path / "old.zip").predict(raw)[0],
                                  model.predict(raw, deterministic=True)[0])
    (tmp_path / "old.json").write_text(json.dumps({**plain, field: value}))
    with pytest.raises(ValueError, match=rf"old\.json: {field} = '{value}': the model acts "
                                         r"through an agent-side action map"):
        SB3Policy.load(tmp_path / "old.zip")


def test_wrong_scenario_and_missing_file_are_clear_errors(trained, tmp_path):
    d, *_ = trained
    with pytest.raises(ValueError, match="observes 30 numbers"):
        SB3Policy.load(d / "model.zip", cfg=load_scenario("formation", sub_masses_kg=[1, 1, 1]))
    with pytest.raises(FileNotFoundError, match="nothing.zip"):
        SB3Policy.load(tmp_path / "nothing.zip")


def test_a_zip_path_is_a_policy_of_the_evaluation(trained):
    d, *_ = trained
    policy = make_policy(str(d / "model.zip"), load_scenario("halo_stationkeeping"))
    assert isinstance(policy, SB3Policy)
    result = evaluate([str(d / "model.zip")], "HaloStationkeeping", n_episodes=2,
                      horizon_days=3.0)
    ev = result.policies[str(d / "model.zip")]
    assert [e.steps for e in ev.episodes] == [3, 3]


def test_residual_mode_adds_the_scaled_model_action_to_the_classical_one(trained, tmp_path):
    pytest.importorskip("tether_gym.agents.classical")
    pytest.importorskip("tether_gym.agents.residual")
    from tether_gym.agents.classical import ClassicalController

    d, model, venv, raw = trained
    shutil.copy(d / "model.zip", tmp_path / "res.zip")
    shutil.copy(d / "model.vecnormalize.pkl", tmp_path / "res.vecnormalize.pkl")
    (tmp_path / "res.json").write_text(json.dumps({"algo": "PPO", "scenario": ENV_ID,
                                                   "residual": "classical",
                                                   "residual_scale": 0.25,
                                                   "overrides": {"horizon_days": 3.0}}))
    policy = SB3Policy.load(tmp_path / "res.zip")
    assert policy.is_residual
    base, _ = ClassicalController(policy.cfg).predict(raw, deterministic=True)
    corr, _ = model.predict(venv.normalize_obs(raw), deterministic=True)
    expected = np.clip(np.asarray(base, float) + 0.25 * np.asarray(corr, float), -1, 1)
    np.testing.assert_allclose(policy.predict(raw)[0], expected.astype(np.float32))
    (tmp_path / "res.json").write_text(json.dumps({"algo": "PPO", "residual": "classical"}))
    with pytest.raises(ValueError, match="residual_scale"):
        SB3Policy.load(tmp_path / "res.zip", cfg=load_scenario("halo_stationkeeping"))
