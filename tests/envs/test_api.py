"""API fixes found by third-party use (issue 10, part 7).

``max_episode_steps`` in every make/make_vec mode, reset options validated before seeding,
SB3VecEnv's per-sub-env methods, Monitor answer and ``is_success``, and non-real actions.
Every test iterates over ``SCENARIOS`` (or takes its first id) instead of naming an id.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecEnvWrapper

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


# --- 3. SB3VecEnv -----------------------------------------------------------------------------
def test_sb3_get_attr_and_env_method_act_per_sub_env():
    dt = dt_days(ANY_ID)
    venv = SB3VecEnv(ANY_ID, 3, horizon_days=2 * dt, render_mode="rgb_array")
    n_act = venv.action_space.shape[0]
    actions = np.zeros((3, n_act), np.float32)
    actions[:, 0] = [-0.5, 0.0, 0.5]  # rows differ
    venv.seed(10)
    venv.reset()
    venv.step(actions)
    # row 2 is the scalar env seeded 12 and given row 2's action
    scalar = TetherFormationEnv(scenario_of(ANY_ID), horizon_days=2 * dt)
    scalar.reset(seed=12)
    scalar.step(actions[2])
    for name in ("state", "tether_length_m", "tether_rate_m_s", "time_days",
                 "parent_position_km"):
        assert np.array_equal(venv.get_attr(name, indices=2)[0], getattr(scalar, name)), name
    assert not np.array_equal(*venv.get_attr("tether_rate_m_s", indices=[0, 2]))
    assert venv.get_attr("config") == [venv.config] * 3  # shared by the batch
    rate = np.full(scalar.n_tethers, 1e-5)
    out = venv.env_method("reel_action", rate, indices=[0, 2])
    assert len(out) == 2 and all(np.array_equal(o, scalar.reel_action(rate)) for o in out)
    frames = venv.env_method("render", indices=[1, 2])
    assert all(np.array_equal(f, g) for f, g in zip(frames, venv.get_images()[1:], strict=True))
    for method in ("reset", "step", "no_such_method"):
        with pytest.raises(AttributeError, match="rows of one TetherFormationVectorEnv batch"):
            venv.env_method(method, indices=0)
    with pytest.raises(AttributeError, match="share its config"):
        venv.set_attr("spin_weight", 2.0, indices=1)
    with pytest.raises(IndexError, match="out of range"):
        venv.get_attr("state", indices=3)
    # Monitor's accessors, per sub-env
    venv.step(actions)
    assert venv.env_method("get_episode_lengths") == [[2], [2], [2]]
    assert venv.env_method("get_total_steps", indices=[0]) == [2]
    rewards = venv.env_method("get_episode_rewards", indices=1)
    assert len(rewards) == 1 and len(rewards[0]) == 1


class _ZeroPolicy:
    def __init__(self, n_act: int):
        self.n_act = n_act

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), self.n_act), np.float32), None


class _ScaledRewards(VecEnvWrapper):
    """A reward-modifying wrapper: evaluate_policy must still report the true returns."""

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        return obs, 10.0 * rewards, dones, infos


def test_evaluate_policy_sees_monitor_statistics_without_warning():
    dt = dt_days(ANY_ID)
    venv = SB3VecEnv(ANY_ID, 2, horizon_days=3 * dt)
    assert venv.env_is_wrapped(Monitor) == [True, True]
    assert venv.env_is_wrapped(gym.wrappers.TimeLimit, indices=0) == [False]
    venv.seed(5)
    wrapped = _ScaledRewards(venv)
    with WarningsAsFailures():
        returns, lengths = evaluate_policy(_ZeroPolicy(venv.action_space.shape[0]), wrapped,
                                           n_eval_episodes=2, return_episode_rewards=True)
    assert lengths == [3, 3]
    # the true (unscaled) returns of sub-envs seeded 5 and 6
    for seed, ret in zip((5, 6), returns, strict=True):
        env = TetherFormationEnv(scenario_of(ANY_ID), horizon_days=3 * dt)
        env.reset(seed=seed)
        expected = sum(env.step(zero_action(env))[1] for _ in range(3))
        assert ret == pytest.approx(expected, rel=1e-12)


def test_is_success_and_success_failures_reach_sb3(monkeypatch):
    """SB3VecEnv copies ``is_success`` (bool) and ``success_failures`` (str) into its infos.

    The vector env may not report these keys yet (another change adds them to its info); when
    its info lacks them this test injects fake ones (sub-env 0 succeeds at every episode end,
    sub-env 1 fails with "fake"), which says nothing about the real success criterion.  Either
    way it checks that SB3VecEnv passes the final info's values through and that SB3 counts
    them in ``ep_success_buffer`` (logged as ``rollout/success_rate``).
    """
    from stable_baselines3 import PPO

    b = 2
    venv = SB3VecEnv(ANY_ID, b, horizon_days=2 * dt_days(ANY_ID))
    inner = venv.venv
    step = inner.step
    faked = []
    seen: list[dict] = []

    def recording_step(actions):
        obs, rewards, terminated, truncated, info = step(actions)
        src = info.get("final_info", info)
        if "is_success" not in src:
            faked.append(True)
            done = terminated | truncated
            fake = {"is_success": done & (np.arange(b) == 0), "_is_success": np.ones(b, bool),
                    "success_failures": np.where(done & (np.arange(b) == 1), "fake", "")
                    .astype(object), "_success_failures": np.ones(b, bool)}
            info.update(fake)
            if "final_info" in info:
                info["final_info"].update(fake)
        seen.append({k: src[k].copy() for k in ("is_success", "success_failures")})
        return obs, rewards, terminated, truncated, info

    monkeypatch.setattr(inner, "step", recording_step)
    venv.reset()
    for _ in range(2):
        _, _, dones, infos = venv.step(np.zeros((b, venv.action_space.shape[0]), np.float32))
    assert dones.all()
    for i, info in enumerate(infos):
        assert type(info["is_success"]) is bool and type(info["success_failures"]) is str
        assert info["is_success"] == bool(seen[-1]["is_success"][i])
        assert info["success_failures"] == str(seen[-1]["success_failures"][i])
    if faked:
        assert [info["is_success"] for info in infos] == [True, False]
        assert [info["success_failures"] for info in infos] == ["", "fake"]
    with WarningsAsFailures():
        model = PPO("MlpPolicy", venv, n_steps=4, batch_size=8, n_epochs=1, seed=0,
                    device="cpu")
        model.learn(8)  # 4 steps per sub-env: two episodes each
    assert len(model.ep_success_buffer) == 4
    if faked:
        assert list(model.ep_success_buffer) == [True, False, True, False]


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
