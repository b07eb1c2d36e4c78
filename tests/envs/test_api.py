"""API fixes found by third-party use (issue 10, part 7).

``max_episode_steps`` in every make/make_vec mode, reset options validated before seeding,
SB3VecEnv's per-sub-env methods, Monitor answer and ``is_success``, and non-real actions.
Every test iterates over ``SCENARIOS`` (or takes its first id) instead of naming an id.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from tether_gym.envs import SCENARIOS
from tether_gym.envs.sb3 import SB3VecEnv
from tether_gym.envs.vector_env import TetherFormationVectorEnv

from .conftest import ENV_IDS, WarningsAsFailures

ANY_ID = ENV_IDS[0]
NOISY = {"theta_noise_deg": 5.0, "phi_noise_deg": 2.0}  # so that the seed shows in the state


def scenario_of(env_id: str) -> str:
    return SCENARIOS[env_id]


# --- 2. reset options validated before the generator is touched ------------------------------
def _bad_options(n_tethers: int) -> list:
    return [{"bogus": 1.0}, {"theta_noise_deg": -1.0}, ["theta_noise_deg"],
            # each bound is valid, but mu_i >= 1/N leaves the parent no mass (drawn after seeding)
            {"mass_ratio_range": [1.2 / max(n_tethers, 2), 1.4 / max(n_tethers, 2)]}]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_reset_options_raise_before_seeding(env_id):
    env, ref = gym.make(env_id), gym.make(env_id)
    env.reset(seed=1, options=NOISY)
    ref.reset(seed=1, options=NOISY)
    for bad in _bad_options(env.unwrapped.n_tethers):
        with pytest.raises(ValueError):
            env.reset(seed=2, options=bad)
    # the failed resets neither reseeded nor advanced the generator
    assert np.array_equal(env.reset(options=NOISY)[0], ref.reset(options=NOISY)[0])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_vector_reset_changes_nothing(env_id):
    venv = TetherFormationVectorEnv(2, scenario_of(env_id))
    ref = TetherFormationVectorEnv(2, scenario_of(env_id))
    venv.reset(seed=1, options=NOISY)
    ref.reset(seed=1, options=NOISY)
    states = venv.states
    bad_calls = [dict(seed=2, options=o) for o in _bad_options(venv.n_tethers)]
    bad_calls += [dict(seed=2, options="theta_noise_deg"), dict(seed=[2, -1]),
                  dict(seed=2, options={"reset_mask": np.array([True])})]
    for kwargs in bad_calls:
        with pytest.raises((ValueError, gym.error.Error)):
            venv.reset(**kwargs)
        assert np.array_equal(venv.states, states)
    assert np.array_equal(venv.reset(options=NOISY)[0], ref.reset(options=NOISY)[0])


# --- 4. actions of non-real dtypes ------------------------------------------------------------
BAD_ACTIONS = [
    (lambda n: np.zeros(n, np.complex128), "complex128"),
    (lambda n: np.zeros(n, np.complex64) + 0.5j, "complex64"),
    (lambda n: np.zeros(n, bool), "bool"),
    (lambda n: np.zeros(n, object), "object"),
    (lambda n: [0.0] * (n - 1) + [1j], "complex128"),
    (lambda n: [True] + [0.0] * (n - 1), "bools"),
    (lambda n: ["0"] * n, "<U1"),
]


@pytest.mark.parametrize("make_bad, fragment", BAD_ACTIONS)
def test_non_real_actions_raise_a_clear_error(make_bad, fragment):
    env = gym.make(ANY_ID)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    venv = TetherFormationVectorEnv(2, scenario_of(ANY_ID))
    venv.reset(seed=0)
    sb3 = SB3VecEnv(ANY_ID, 2)
    sb3.reset()
    batched = make_bad(2 * n)
    batched = (np.reshape(batched, (2, n)) if isinstance(batched, np.ndarray)
               else [batched[:n], batched[n:]])
    message = rf"action must be numeric.*{fragment}.*allowed real numbers"
    with WarningsAsFailures():  # no ComplexWarning on the way
        with pytest.raises(ValueError, match=message):
            env.step(make_bad(n))
        with pytest.raises(ValueError, match=message):
            venv.step(batched)
        with pytest.raises(ValueError, match=message):
            sb3.step(batched)


def test_real_actions_of_any_float_or_int_dtype_are_accepted():
    env = gym.make(ANY_ID)
    n = env.action_space.shape[0]
    values = [1, -1] + [0] * (n - 2)  # exactly representable in every dtype below
    env.reset(seed=0)
    expected = env.step(np.array(values, np.float64))[0]
    candidates = [np.array(values, dt) for dt in (np.float16, np.float32, np.float64, np.int8,
                                                  np.int64)]
    candidates += [np.array(np.abs(values), np.uint8), values, tuple(float(v) for v in values)]
    with WarningsAsFailures():
        for action in candidates:
            env.reset(seed=0)
            obs = env.step(action)[0]
            if np.min(action) >= 0:  # the unsigned one differs in sign, on purpose
                assert not np.array_equal(obs, expected)
            else:
                assert np.array_equal(obs, expected), np.asarray(action).dtype
