"""Property-based: random action programs never produce NaN/inf; every ending has a reason."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tether_gym.envs import core

from .conftest import ENV_IDS

REASONS = set(core.TERMINATION_REASONS) - {""}
_ENVS: dict = {}


def _env(env_id):
    if env_id not in _ENVS:
        _ENVS[env_id] = gym.make(env_id).unwrapped
    return _ENVS[env_id]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    env_id=st.sampled_from(ENV_IDS),
    seed=st.integers(0, 2**31 - 1),
    action_seed=st.integers(0, 2**31 - 1),
    amplitude=st.floats(0.0, 3.0),
    hold=st.integers(1, 40),
    bias=st.lists(st.floats(-0.6, 0.6), min_size=5, max_size=5),
)
def test_random_action_programs_stay_finite(env_id, seed, action_seed, amplitude, hold, bias):
    env = _env(env_id)
    obs, info = env.reset(seed=seed)
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    rng = np.random.default_rng(action_seed)
    bias = np.asarray(bias)
    action = bias
    for k in range(env.horizon_steps + 1):
        if k % hold == 0:  # piecewise-constant programs: long reel-outs, bang-bang thrust
            action = np.clip(bias + amplitude * rng.uniform(-1, 1, 5), -2.0, 2.0)
        obs, reward, term, trunc, info = env.step(action.astype(np.float32))
        assert np.all(np.isfinite(obs)), (k, obs)
        assert env.observation_space.contains(obs), (k, obs)
        assert np.isfinite(reward)
        for key in core.METRICS:
            assert not np.isnan(info[key]), key
        if term:
            assert info["termination_reason"] in REASONS
            break
        assert info["termination_reason"] == ""
        if trunc:
            assert k + 1 == env.horizon_steps
            break
    else:
        raise AssertionError("the episode neither terminated nor truncated at its horizon")
