"""API fixes found by third-party use (issue 10, part 7).

``max_episode_steps`` in every make/make_vec mode, reset options validated before seeding,
SB3VecEnv's per-sub-env methods, Monitor answer and ``is_success``, and non-real actions.
Every test iterates over ``SCENARIOS`` (or takes its first id) instead of naming an id.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from tether_gym.envs import SCENARIOS, TetherFormationEnv, core, load_scenario
from tether_gym.envs.config import ConfigError
from tether_gym.envs.sb3 import SB3VecEnv
from tether_gym.envs.vector_env import TetherFormationVectorEnv

from .conftest import ENV_IDS, WarningsAsFailures

ANY_ID = ENV_IDS[0]
MODES = ("sync", "async", "vector_entry_point", None)
NOISY = {"theta_noise_deg": 5.0, "phi_noise_deg": 2.0}  # so that the seed shows in the state


def scenario_of(env_id: str) -> str:
    return SCENARIOS[env_id]


def dt_days(env_id: str) -> float:
    return load_scenario(scenario_of(env_id)).task.control_interval_days


def horizon_of(env_id: str) -> int:
    return core.horizon_steps(load_scenario(scenario_of(env_id)).task)


def zero_action(env) -> np.ndarray:
    return np.zeros(env.action_space.shape, np.float32)


# --- 1. max_episode_steps ---------------------------------------------------------------------
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_vec_takes_max_episode_steps_in_every_mode(env_id, mode):
    k = 3
    envs = gym.make_vec(env_id, 2, vectorization_mode=mode, max_episode_steps=k)
    try:
        envs.reset(seed=0)
        for step in range(1, k + 1):
            obs, _, term, trunc, _ = envs.step(zero_action(envs))
            assert not term.any()
            assert trunc.tolist() == [step == k] * 2
            if mode in ("vector_entry_point", None):
                # the env truncates itself: the observation's horizon fraction follows K
                assert obs[:, -1] == pytest.approx([1.0 - step / k] * 2, abs=1e-6)
        if mode in ("vector_entry_point", None):
            assert isinstance(envs.unwrapped, TetherFormationVectorEnv)
            assert envs.spec.max_episode_steps == k == envs.unwrapped.horizon_steps
        else:
            # gymnasium consumes max_episode_steps (TimeLimit on each sub-env); the vector-level
            # spec is gymnasium's copy of the registered one, so only the sub-envs state K
            assert [s.max_episode_steps for s in envs.get_attr("spec")] == [k, k]
    finally:
        envs.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spec_states_the_horizon_in_steps(env_id):
    h = horizon_of(env_id)
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == h == env.unwrapped.horizon_steps
    assert not _has_time_limit(env)  # the env truncates itself
    assert gym.make_vec(env_id, 2).spec.max_episode_steps == h
    # a horizon_days override moves the stated horizon with it
    short = gym.make(env_id, horizon_days=2 * dt_days(env_id))
    assert short.spec.max_episode_steps == 2
    # re-making from the spec (as check_env does) gives the same horizon (TimeLimit agrees)
    again = gym.make(short.spec)
    for env_ in (short, again):
        env_.reset(seed=0)
        flags = [env_.step(zero_action(env_))[3] for _ in range(2)]
        assert flags == [False, True]
    assert gym.make_vec(short.spec, 2).spec.max_episode_steps == 2


def _has_time_limit(env) -> bool:
    while isinstance(env, gym.Wrapper):
        if isinstance(env, gym.wrappers.TimeLimit):
            return True
        env = env.env
    return False


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_max_episode_steps_sets_the_env_horizon(env_id):
    k = 4
    scenario = scenario_of(env_id)
    env = TetherFormationEnv(scenario, max_episode_steps=k)
    assert env.config == TetherFormationEnv(scenario, horizon_days=k * dt_days(env_id)).config
    assert env.horizon_steps == k
    env.reset(seed=0)
    for step in range(1, k + 1):
        obs, _, term, trunc, _ = env.step(zero_action(env))
        assert (term, trunc) == (False, step == k)
        assert obs[-1] == pytest.approx(1.0 - step / k, abs=1e-6)
    venv = SB3VecEnv(env_id, 2, max_episode_steps=k)
    venv.reset()
    for step in range(1, k + 1):
        _, _, dones, infos = venv.step(np.zeros((2, env.action_space.shape[0]), np.float32))
        assert dones.tolist() == [step == k] * 2
    assert [info["episode"]["l"] for info in infos] == [k, k]


def test_gym_make_max_episode_steps_is_gymnasiums_time_limit():
    """gym.make consumes max_episode_steps itself (the env never sees it): TimeLimit(K)."""
    k = 2
    env = gym.make(ANY_ID, max_episode_steps=k)
    assert _has_time_limit(env) and env.spec.max_episode_steps == k
    assert env.unwrapped.spec.max_episode_steps == horizon_of(ANY_ID)  # the env's own
    env.reset(seed=0)
    assert [env.step(zero_action(env))[3] for _ in range(k)] == [False, True]


def test_conflicting_or_bad_max_episode_steps_raise():
    scenario, dt = scenario_of(ANY_ID), dt_days(ANY_ID)
    conflict = r"max_episode_steps = 3 conflicts with horizon_days = "
    with pytest.raises(ConfigError, match=conflict):
        TetherFormationEnv(scenario, horizon_days=5 * dt, max_episode_steps=3)
    with pytest.raises(ConfigError, match=conflict):
        TetherFormationVectorEnv(2, scenario, task={"horizon_days": 5 * dt}, max_episode_steps=3)
    with pytest.raises(ConfigError, match=conflict):
        gym.make_vec(ANY_ID, 2, horizon_days=5 * dt, max_episode_steps=3)
    # a pair that agrees is fine; None and -1 (gymnasium's "no limit") keep the horizon
    assert TetherFormationEnv(scenario, horizon_days=3 * dt, max_episode_steps=3).horizon_steps == 3
    for keep in (None, -1):
        venv = TetherFormationVectorEnv(1, scenario, max_episode_steps=keep)
        assert venv.horizon_steps == horizon_of(ANY_ID)
    for bad in (0, -2, 2.5, True, "3"):
        with pytest.raises(ConfigError, match=r"max_episode_steps = .* must be an integer >= 1"):
            TetherFormationEnv(scenario, max_episode_steps=bad)
    with pytest.raises(ConfigError, match=r"max_episode_steps = 100000000 sets task.horizon_days"):
        TetherFormationVectorEnv(1, scenario, max_episode_steps=100_000_000)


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
