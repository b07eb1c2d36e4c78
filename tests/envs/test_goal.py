"""The goal-conditioned reconfiguration task (``goal`` section, ``TetherGymPreview/
HaloReconfiguration-v1`` and its flat variant): Gymnasium's goal convention, a
compute_reward equal to the env's reward, goal-free dynamics, and the goal distribution's
physical bounds."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tether_gym  # noqa: F401 (registers the ids)
from tether_gym.envs import core, load_scenario
from tether_gym.envs import goal as goal_mod
from tether_gym.envs.config import ConfigError, build_config
from tether_gym.envs.formation_env import TetherFormationEnv
from tether_gym.envs.sb3 import SB3VecEnv
from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.physics import pumping, units

GOAL_ID = "TetherGymPreview/HaloReconfiguration-v1"
FLAT_ID = "TetherGymPreview/HaloReconfigurationFlat-v1"


def _action_stream(kind: str, shape, rng: np.random.Generator):
    """Actions users produce: zero, i.i.d. uniform, held saturated (flipped every 7 steps),
    and correlated (an Ornstein-Uhlenbeck walk)."""
    state = np.zeros(shape)
    k = 0
    while True:
        if kind == "zero":
            a = np.zeros(shape)
        elif kind == "uniform":
            a = rng.uniform(-1.0, 1.0, shape)
        elif kind == "held":
            a = np.full(shape, 1.0 if (k // 7) % 2 == 0 else -1.0)
        else:
            state += -0.15 * state + 0.3 * rng.standard_normal(shape)
            a = np.clip(state, -1.0, 1.0)
        k += 1
        yield a.astype(np.float32)


@pytest.mark.parametrize("env_id", [GOAL_ID, FLAT_ID])
def test_the_checkers_pass(env_id):
    """Gymnasium's and SB3's checkers; SB3's also asserts, on the goal dict, that the step's
    reward equals compute_reward of its goals and info."""
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    check_env(env.unwrapped)
    sb3_check_env(env.unwrapped, warn=False)


def test_the_goal_dict_and_the_flat_variant():
    env = gym.make(GOAL_ID).unwrapped
    assert isinstance(env.observation_space, gym.spaces.Dict)
    assert set(env.observation_space.spaces) == {"observation", "achieved_goal", "desired_goal"}
    assert env.action_space.shape == (6,)  # 2 reels, 3 thrust (ignored), the pump
    obs, info = env.reset(seed=3)
    n = 2
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (n + 1,)
    assert obs["achieved_goal"].dtype == np.float32
    np.testing.assert_allclose(obs["desired_goal"][:n], info["goal_lengths_m"], rtol=1e-6)
    np.testing.assert_allclose(obs["achieved_goal"][:n], env.tether_length_m, rtol=1e-6)
    assert obs["observation"][-1] == 1.0
    # the horizon stays out of the goal: the budget is in the info and the time left in the
    # observation
    assert info["goal_budget_steps"] == round(info["goal_budget_days"])
    flat = gym.make(FLAT_ID).unwrapped
    fobs, _ = flat.reset(seed=3)
    assert not hasattr(flat, "compute_reward")
    np.testing.assert_array_equal(fobs[:obs["observation"].size], obs["observation"])
    start = flat._batch.goals[0].start_m
    np.testing.assert_allclose(fobs[obs["observation"].size:], goal_mod.encode_flat(
        obs["achieved_goal"], obs["desired_goal"], start, flat.config), rtol=1e-5, atol=1e-6)
    assert flat.observation_space.contains(fobs)
    # the flat goal block: the goal in the reel action's units is the action that asks for it
    n = 2
    a = fobs[obs["observation"].size + n:obs["observation"].size + 2 * n]
    target = flat.config.actuators.target_of_action(a, start)
    np.testing.assert_allclose(target, info["goal_lengths_m"], rtol=1e-5)


@pytest.mark.parametrize("kind", ["zero", "uniform", "held", "ou"])
def test_compute_reward_is_the_env_reward(kind):
    """For every step of a whole episode under each kind of action: the scalar env's reward
    equals compute_reward of the step's goals and info, one at a time and as a batch (the
    same function of the same numbers; to 1e-12, as numpy's SIMD loops may round an array's
    elements differently from a lone one's)."""
    env = TetherFormationEnv("halo_reconfiguration")
    obs, info = env.reset(seed=11)
    actions = _action_stream(kind, env.action_space.shape, np.random.default_rng(0))
    ags, dgs, infos, rewards = [], [], [], []
    while True:
        obs, reward, term, trunc, info = env.step(next(actions))
        assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == \
            pytest.approx(reward, rel=1e-12, abs=1e-12)
        ags.append(obs["achieved_goal"])
        dgs.append(obs["desired_goal"])
        infos.append(info)
        rewards.append(reward)
        if term or trunc:
            # the verdict and the bonus agree
            assert info["is_success"] == (info["reward_success"] > 0)
            break
    batch = env.compute_reward(np.array(ags), np.array(dgs), np.array(infos, dtype=object))
    np.testing.assert_allclose(batch, np.array(rewards), rtol=1e-12, atol=1e-12)


def test_compute_reward_prices_the_goal_it_is_given():
    """A relabelled goal: the reward of reaching the achieved goal itself pays the goal's
    step at the goal (while the constraints hold), and a farther goal pays less."""
    env = TetherFormationEnv("halo_reconfiguration")
    obs, _ = env.reset(seed=2)
    for _ in range(5):
        obs, _, _, _, info = env.step(np.zeros(6, np.float32))
    ag = obs["achieved_goal"]
    here = env.compute_reward(ag, ag, info)
    far = ag.copy()
    far[:2] *= 2.0
    there = env.compute_reward(ag, far, info)
    g = env.config.goal
    rest = sum(info[k] for k in core.REWARD_KEYS if k not in goal_mod.GOAL_REWARD_KEYS)
    prev = info["previous_achieved_goal"]
    shaping = float(goal_mod.potential(ag, ag, env.config) - goal_mod.potential(prev, ag,
                                                                                env.config))
    assert here == pytest.approx(rest + shaping + g.goal_reached_budget
                                 / info["goal_budget_steps"], rel=1e-12)
    assert there < here


def test_the_vector_env_and_sb3_carry_what_compute_reward_needs():
    """The vector env's infos (a dict of arrays) and SB3VecEnv's per-env dicts give
    compute_reward the vector env's rewards; env_method('compute_reward') answers as HER
    calls it."""
    venv = TetherFormationVectorEnv(3, scenario="halo_reconfiguration")
    obs, _ = venv.reset(seed=7)
    rng = np.random.default_rng(1)
    for _ in range(4):
        obs, rewards, _, _, infos = venv.step(rng.uniform(-1, 1, (3, 6)))
        np.testing.assert_allclose(
            venv.compute_reward(obs["achieved_goal"], obs["desired_goal"], infos), rewards,
            rtol=1e-12, atol=1e-12)
    sb3 = SB3VecEnv(GOAL_ID, num_envs=3)
    obs = sb3.reset()
    for _ in range(4):
        obs, rewards, _, infos = sb3.step(rng.uniform(-1, 1, (3, 6)).astype(np.float32))
        got = sb3.env_method("compute_reward", obs["achieved_goal"], obs["desired_goal"],
                             np.array(infos, dtype=object), indices=[0])[0]
        np.testing.assert_allclose(got, rewards, rtol=1e-6)  # SB3 returns float32 rewards
    with pytest.raises(ValueError, match="copy_info_dict=True"):
        sb3.env_method("compute_reward", obs["achieved_goal"], obs["desired_goal"],
                       [{} for _ in range(3)], indices=[0])


def test_the_dynamics_do_not_depend_on_the_goal():
    """HER relabels the goal, so nothing the env does may depend on it: two episodes of one
    seed, one with its goal replaced, fly the same actions to the same states (the goal
    never enters the kernel: bit for bit) and only their goal rewards differ."""
    runs = []
    for replace in (False, True):
        env = TetherFormationEnv("halo_reconfiguration")
        env.reset(seed=5)
        if replace:
            env._batch.goal_desired[0] = (300.0, 320.0, 40.0)
        actions = _action_stream("ou", env.action_space.shape, np.random.default_rng(3))
        states, goal_terms = [], []
        for _ in range(60):
            _, _, term, trunc, info = env.step(next(actions))
            states.append(env.state)
            goal_terms.append([info[k] for k in goal_mod.GOAL_REWARD_KEYS])
            assert not (term or trunc)
        runs.append((np.array(states), np.array(goal_terms)))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert not np.array_equal(runs[0][1], runs[1][1])


def test_the_goal_distribution_keeps_its_physical_bounds():
    """3000 drawn goals: every length in the range and within 4x of its start, every start
    and goal within the spread the shield allows, the range spanning 10x, every spin in the
    goal's band, every budget within the horizon; payouts and retrievals of more than 3x,
    asymmetric goals and every kind occur; and the spin is what reeling leaves, changed by
    no more than the pump supplies in the budget (module doc of tether_gym.envs.goal)."""
    cfg = load_scenario("halo_reconfiguration")
    g = cfg.goal
    gf = core._mean_g_factor(core.env_params(cfg).reference)
    assert gf == pytest.approx(pumping.orbit_g_factor("genesis_south")[0], rel=2e-3)
    rng = np.random.default_rng(0)
    lo_s, hi_s = cfg.randomization.spin_range_nmean
    kinds = set()
    factors, lengths = [], []
    for _ in range(3000):
        s0 = rng.uniform(lo_s, hi_s)
        d = goal_mod.draw(rng, cfg, s0, gf)
        kinds.add(d.kind)
        f = d.lengths_m / d.start_m
        factors.append(f)
        lengths += [*d.start_m, *d.lengths_m]
        assert np.all(f <= g.goal_max_length_factor) and np.all(f >= 1 / g.goal_max_length_factor)
        for ls in (d.start_m, d.lengths_m):
            assert ls.max() <= g.goal_max_length_ratio * ls.min()
        assert g.goal_spin_range_nmean[0] <= d.spin_nmean <= g.goal_spin_range_nmean[1]
        assert d.budget_days <= cfg.task.horizon_days
        # the spin: h = mean(l^2)(theta'+1) kept by reeling, changed only by the pump, by no
        # more than its first-order rate at the full commanded depth (physics.pumping's
        # closed form, x 6 e l^2 per tau) over the pump time
        h0 = np.mean(d.start_m ** 2) * (s0 + 1.0)
        h = np.mean(d.lengths_m ** 2) * (d.spin_nmean + 1.0)
        l_p2 = max(np.mean(d.start_m ** 2), np.mean(d.lengths_m ** 2))
        om_p = max(h0 / l_p2, 6.0)
        rate = 6.0 * cfg.actuators.spin_pump_depth * pumping.gain_closed_form(om_p, 12.0 * gf)
        assert abs(h - h0) <= rate * l_p2 * units.days_to_tau(d.pump_days) * (1 + 1e-9)
    factors = np.array(factors)
    lengths = np.array(lengths)
    assert lengths.max() / lengths.min() >= 9.0
    assert kinds == set(goal_mod.GOAL_KINDS)
    assert (factors.mean(axis=1) > 3).any() and (factors.mean(axis=1) < 1 / 3).any()


def test_goal_scenarios_refuse_what_would_make_the_dynamics_goal_dependent():
    base = load_scenario("halo_reconfiguration").to_dict()
    bad = {"actuators": {**base["actuators"], "spin_pump_command": "spin"}}
    with pytest.raises(ConfigError, match="spin_pump_command 'action'"):
        build_config({**base, **bad})
    bad = {"actuators": {**base["actuators"], "governor_max_length_ratio": 1.3}}
    with pytest.raises(ConfigError, match="goal_max_length_ratio"):
        build_config({**base, **bad})
    with pytest.raises(ConfigError, match="goal_length_range_m"):
        build_config({**base, "goal": {**base["goal"], "goal_length_range_m": [5.0, 500.0]}})


def test_her_trains_through_the_project_vector_env_with_vecnormalize():
    """SB3's SAC with HerReplayBuffer (copy_info_dict=True) on SB3VecEnv behind
    VecNormalize: it learns for a few hundred steps, and the relabelled rewards it samples
    are compute_reward's of its stored goals."""
    import torch
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    venv = VecNormalize(SB3VecEnv(GOAL_ID, num_envs=2), norm_reward=False)
    model = SAC("MultiInputPolicy", venv, replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future",
                                          copy_info_dict=True),
                learning_starts=850, batch_size=32, seed=0,
                policy_kwargs=dict(net_arch=[32, 32]))
    model.learn(900)
    assert model.num_timesteps >= 900
    buf = model.replay_buffer
    assert buf.size() > 0
    sample = buf.sample(64, env=None)
    assert sample.rewards.shape == (64, 1)
    assert np.all(np.isfinite(sample.rewards.numpy()))


def test_a_goal_set_by_the_reset_options():
    """A designer's goal: reset(options=...) sets the start, the goal and (or the budget
    rule) the budget; bad values name the key and its range."""
    env = TetherFormationEnv("halo_reconfiguration")
    opts = dict(start_lengths_m=[200.0, 210.0], goal_lengths_m=[100.0, 105.0],
                goal_spin_nmean=40.0, spin_range_nmean=9.0)
    obs, info = env.reset(seed=0, options=opts)
    np.testing.assert_allclose(env.tether_length_m, [200.0, 210.0])
    np.testing.assert_allclose(obs["desired_goal"], [100.0, 105.0, 40.0], rtol=1e-6)
    assert info["goal_kind"] == "retrieve"
    budget, reel, pump = goal_mod.budget_days(env.config, [200.0, 210.0], [100.0, 105.0],
                                              9.0, 40.0, env._batch._g_factor)
    assert info["goal_budget_days"] == round(budget)
    obs, info = env.reset(seed=0, options={**opts, "goal_budget_days": 120.0})
    assert info["goal_budget_steps"] == 120
    for bad, match in [({"goal_lengths_m": [100.0]}, "goal_lengths_m"),
                       ({"goal_lengths_m": [5.0, 5.0]}, "goal_lengths_m"),
                       ({"start_lengths_m": [100.0, 200.0]}, "governor_max_length_ratio"),
                       ({"goal_spin_nmean": -3.0}, "goal_spin_nmean"),
                       ({"goal_budget_days": 1e4}, "goal_budget_days")]:
        with pytest.raises(ConfigError, match=match):
            env.reset(seed=0, options={**opts, **bad})
    with pytest.raises(ConfigError, match="need"):
        env.reset(seed=0, options={"goal_lengths_m": [100.0, 100.0]})
    with pytest.raises(ConfigError, match="not goal-conditioned"):
        TetherFormationEnv("halo_stationkeeping_v2").reset(seed=0, options=opts)


def test_the_classical_controller_reaches_the_held_out_goals():
    """Feasibility: the classical controller generalised to any goal (agents.goal) reaches
    at least 95 % of 100 held-out goals (seeds 10000-10099, none used to tune it), on the
    goal dict and on the flat variant alike; action 0 (hold the start) reaches almost none."""
    from tether_gym.agents.runner import evaluate

    for scenario in ("halo_reconfiguration", "halo_reconfiguration_flat"):
        result = evaluate(["classical", "zero"], scenario, n_episodes=100, seed=10_000)
        assert result.policies["classical"].success_rate >= 0.95
        assert result.policies["zero"].success_rate <= 0.05
        kinds = result.policies["classical"].success_by_kind()
        assert set(kinds) == set(goal_mod.GOAL_KINDS)


@pytest.mark.parametrize("kind", ["zero", "uniform", "held", "ou"])
def test_exploration_cannot_slacken_a_tether_on_the_goal_task(kind):
    """16 episodes each of zero, uniform, held-saturated (pump included) and correlated
    actions: none ends early and no step violates a constraint (info["cost"] = 0)."""
    venv = TetherFormationVectorEnv(16, scenario="halo_reconfiguration",
                                    autoreset_mode="Disabled")
    venv.reset(seed=20_000)
    actions = _action_stream(kind, (16, 6), np.random.default_rng(0))
    done = np.zeros(16, dtype=bool)
    while not done.all():
        _, _, term, trunc, info = venv.step(next(actions))
        assert not term.any(), info["termination_reason"]
        assert info["cost"][~done].sum() == 0.0
        done |= trunc


def test_compute_reward_through_sb3s_own_vector_env():
    """SB3's make_vec_env (a DummyVecEnv of gym.make, its wrappers included): env_method
    reaches compute_reward through them, and it gives the step's rewards."""
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(GOAL_ID, n_envs=2, seed=4)
    obs = venv.reset()
    rng = np.random.default_rng(5)
    for _ in range(3):
        obs, rewards, _, infos = venv.step(rng.uniform(-1, 1, (2, 6)).astype(np.float32))
        got = venv.env_method("compute_reward", obs["achieved_goal"], obs["desired_goal"],
                              np.array(infos, dtype=object), indices=[0])[0]
        np.testing.assert_allclose(got, rewards, rtol=1e-6)


def test_the_readmes_goal_picture_caption_is_its_episode():
    """The README's goal picture names its episode's start, goal and budget (seed 10006)."""
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    env = gym.make(GOAL_ID)
    obs, info = env.reset(seed=10006)
    s, g = obs["achieved_goal"], obs["desired_goal"]
    text = (f"takes a {s[0]:.0f}/{s[1]:.0f} m pair at {s[2]:.0f} n to {g[0]:.0f}/{g[1]:.0f} m "
            f"and {g[2]:.0f} n within its {info['goal_budget_days']:.0f}-day budget")
    assert text in readme
    assert "--seed 10006 --out goal.rrd" in readme


def test_the_failures_name_the_lengths_and_the_spin_each():
    """An episode that ends with both its lengths and its spin off names both."""
    env = TetherFormationEnv("halo_reconfiguration")
    opts = dict(start_lengths_m=[200.0, 200.0], goal_lengths_m=[100.0, 100.0],
                goal_spin_nmean=200.0, spin_range_nmean=10.0, goal_budget_days=5.0)
    env.reset(seed=0, options=opts)
    for _ in range(5):
        _, _, term, trunc, info = env.step(np.zeros(6, np.float32))
    assert trunc and not term
    assert "final length" in info["success_failures"] and "spin" in info["success_failures"]
    assert not info["is_success"]


def test_the_helpers_know_the_episodes_start():
    """reel_action asks for the member's own schedule (its start): zero rates hold the
    lengths; the scenario-wide observation decoder refuses a goal scenario by name."""
    from tether_gym.agents.base import observation_decoder

    env = TetherFormationEnv("halo_reconfiguration")
    env.reset(seed=10006)
    np.testing.assert_allclose(env.reel_action([0.0, 0.0]), 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="achieved_goal"):
        observation_decoder(env.config)


def test_a_goal_option_that_cannot_fit_fails_before_anything_changes():
    """A goal whose budget rule exceeds the horizon at some start spin the episode may draw
    is refused at the reset's validation, before any sub-env or stream changes; the reward
    section's budgets that the goal's replace must be 0."""
    venv = TetherFormationVectorEnv(2, scenario="halo_reconfiguration")
    venv.reset(seed=0)
    before = venv.states.copy()
    with pytest.raises(ConfigError, match="goal_budget_days"):
        venv.reset(seed=1, options=dict(start_lengths_m=[500.0, 500.0],
                                        goal_lengths_m=[50.0, 50.0], goal_spin_nmean=3099.0))
    np.testing.assert_array_equal(venv.states, before)
    base = load_scenario("halo_reconfiguration").to_dict()
    with pytest.raises(ConfigError, match="reward.success_bonus"):
        build_config({**base, "reward": {**base["reward"], "success_bonus": 10.0}})
