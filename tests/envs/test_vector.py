"""The native vector env reproduces the scalar env exactly; the SB3 adapter trains."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_gym.envs import core
from tether_gym.envs.sb3 import SB3VecEnv
from tether_gym.envs.vector_env import TetherFormationVectorEnv

from .conftest import ENV_IDS, WarningsAsFailures, random_actions

N_ENVS = 3


def scalar_rollouts(env_id, seeds, actions, **kw):
    """Scalar envs stepped with the same actions, resetting (unseeded) like NEXT_STEP."""
    envs = [gym.make(env_id, **kw).unwrapped for _ in seeds]
    obs = np.array([e.reset(seed=s)[0] for e, s in zip(envs, seeds, strict=True)])
    states = [np.array([e.state for e in envs])]
    observations = [obs]
    rewards, terms, truncs = [], [], []
    pending = [False] * len(envs)
    for a in actions:
        row_o, row_r, row_te, row_tr = [], [], [], []
        for i, e in enumerate(envs):
            if pending[i]:
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
                pending[i] = False
            else:
                o, r, te, tr, _ = e.step(a[i])
                pending[i] = te or tr
            row_o.append(o)
            row_r.append(r)
            row_te.append(te)
            row_tr.append(tr)
        observations.append(np.array(row_o))
        rewards.append(row_r)
        terms.append(row_te)
        truncs.append(row_tr)
        states.append(np.array([e.state for e in envs]))
    return (np.array(observations), np.array(rewards), np.array(terms), np.array(truncs),
            np.array(states))


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("parallel", [False, True])
def test_vector_env_equals_scalar_envs_exactly(env_id, parallel):
    # a short horizon so that every sub-env truncates and autoresets within the rollout
    kw = dict(horizon_days=6.0 if "Static" not in env_id else 3.0)
    seeds = [11, 12, 13]
    rng = np.random.default_rng(5)
    actions = random_actions(rng, 14 * N_ENVS, 5, scale=0.5).reshape(14, N_ENVS, 5)
    obs_s, rew_s, te_s, tr_s, st_s = scalar_rollouts(env_id, seeds, actions, **kw)
    venv = gym.make_vec(env_id, num_envs=N_ENVS, vectorization_mode="vector_entry_point",
                        parallel=parallel, **kw)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    obs, _ = venv.reset(seed=11)
    observations, rewards, terms, truncs = [obs], [], [], []
    states = [venv.unwrapped.states]
    for a in actions:
        obs, r, te, tr, info = venv.step(a)
        observations.append(obs)
        rewards.append(r)
        terms.append(te)
        truncs.append(tr)
        states.append(venv.unwrapped.states)
    assert np.array_equal(np.array(states), st_s)  # bit for bit
    assert np.array_equal(np.array(observations), obs_s)
    assert np.array_equal(np.array(rewards), rew_s)
    assert np.array_equal(np.array(terms), te_s) and np.array_equal(np.array(truncs), tr_s)
    assert np.array(truncs).any() or np.array(terms).any()


def test_same_step_autoreset_and_infos():
    venv = TetherFormationVectorEnv(2, scenario="halo_stationkeeping", horizon_days=2.0,
                                    autoreset_mode=AutoresetMode.SAME_STEP)
    obs0, info = venv.reset(seed=0)
    assert info["tether_length_m"].shape == (2, 2) and info["_spin_nmean"].all()
    venv.step(np.zeros((2, 5)))
    obs, r, te, tr, info = venv.step(np.zeros((2, 5)))
    assert tr.all() and not te.any()
    assert info["_final_obs"].all() and info["final_info"]["time_days"] == pytest.approx([2, 2])
    # the returned observation starts the next episode (horizon fraction left = 1)
    assert np.all(obs[:, -1] == 1.0) and np.all(info["final_obs"][0][-1] == 0.0)
    assert info["time_days"] == pytest.approx([0.0, 0.0])


def test_vector_env_errors():
    venv = TetherFormationVectorEnv(2, scenario="halo_deployment")
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 5)))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinite entries at \\[\\(1, 3\\)\\]"):
        a = np.zeros((2, 5))
        a[1, 3] = np.nan
        venv.step(a)
    with pytest.raises(ValueError, match=r"expected \(2, 5\)"):
        venv.step(np.zeros(5))
    with pytest.raises(ValueError, match="seed has 3 entries"):
        venv.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="num_envs"):
        TetherFormationVectorEnv(0, scenario="halo_deployment")


def test_sb3_adapter_rollouts_and_training():
    from stable_baselines3 import PPO

    venv = SB3VecEnv("TetherGym/HaloStationkeeping-v1", 4, horizon_days=3.0)
    venv.seed(3)
    obs = venv.reset()
    assert obs.shape == (4, venv.observation_space.shape[0]) and obs.dtype == np.float32
    dones_seen = 0
    for _ in range(3):
        obs, rew, dones, infos = venv.step(np.zeros((4, 5), np.float32))
        for d, info in zip(dones, infos, strict=True):
            if d:
                dones_seen += 1
                assert info["TimeLimit.truncated"] is True
                assert info["terminal_observation"].shape == obs.shape[1:]
                assert info["episode"]["l"] == 3
    assert dones_seen == 4
    # the same seeds as scalar envs: first observation of sub-env 1 = scalar env seeded 4
    venv.seed(3)
    first = venv.reset()
    scalar = gym.make("TetherGym/HaloStationkeeping-v1", horizon_days=3.0)
    assert np.array_equal(first[1], scalar.reset(seed=4)[0])
    with WarningsAsFailures():
        model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0,
                    device="cpu")
        model.learn(64)
    action, _ = model.predict(first, deterministic=True)
    assert action.shape == (4, 5)


def test_reward_terms_match_info_in_vector_env():
    venv = TetherFormationVectorEnv(4, scenario="halo_retrieval")
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    for a in random_actions(rng, 5 * 4, 5).reshape(5, 4, 5):
        _, r, te, _, info = venv.step(a)
        total = sum(info[k] for k in core.REWARD_KEYS)
        assert r == pytest.approx(total, rel=1e-12, abs=1e-12)


def test_disabled_autoreset_freezes_ended_sub_envs():
    venv = TetherFormationVectorEnv(2, scenario="halo_stationkeeping", max_episode_steps=4,
                                    autoreset_mode=AutoresetMode.DISABLED)
    zero = np.zeros((2, 5))
    venv.reset(seed=0, options={"injection_velocity_m_s": 0.0})
    for _ in range(2):
        venv.step(zero)
    # sub-env 0 restarts: sub-env 1 reaches the 4-step horizon two steps before it
    venv.reset(options={"reset_mask": np.array([True, False])})
    for _ in range(2):
        _, _, _, tr, _ = venv.step(zero)
    assert tr.tolist() == [False, True]
    frozen = venv.states[1].copy()
    obs, r, te, tr, _ = venv.step(zero)
    assert np.array_equal(venv.states[1], frozen) and r[1] == 0.0 and not (te[1] or tr[1])
    obs, info = venv.reset(options={"reset_mask": np.array([False, True])})
    # the last observation is the fraction of the horizon left: sub-env 0 is 3 steps in
    assert obs[1, -1] == 1.0 and obs[0, -1] == pytest.approx(1.0 - 3 / 4)
