"""The scalar env against gymnasium's and SB3's checkers, and its contract."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from tether_gym.envs import core
from tether_gym.envs.config import ConfigError

from .conftest import ENV_IDS, NO_NOISE, PREVIEW_IDS, WarningsAsFailures, random_actions


@pytest.mark.parametrize("env_id", ENV_IDS + PREVIEW_IDS)
def test_gymnasium_check_env(env_id):
    with WarningsAsFailures():
        env = gym.make(env_id)
        check_env(env.unwrapped)
        # the passive checker of gym.make sees reset and step too
        env.reset(seed=0)
        env.step(env.action_space.sample())


@pytest.mark.parametrize("env_id", ENV_IDS + PREVIEW_IDS)
def test_sb3_check_env(env_id):
    with WarningsAsFailures():
        sb3_check_env(gym.make(env_id).unwrapped, warn=True)


def test_check_env_with_rgb_array_rendering():
    with WarningsAsFailures():
        env = gym.make("TetherGym/HaloDeployment-v1", render_mode="rgb_array")
        check_env(env.unwrapped)
        env.reset(seed=0)
        frame = env.render()
    assert frame.shape == (256, 256, 3) and frame.dtype == np.uint8
    assert frame.std() > 0


def test_record_video_writes_an_mp4(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = gym.make("TetherGym/HaloDeployment-v1", render_mode="rgb_array", horizon_days=10.0)
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda ep: True, name_prefix="deploy")
    env.reset(seed=0)
    done = False
    while not done:
        *_, term, trunc, _ = env.step(np.zeros(5, np.float32))
        done = term or trunc
    env.close()
    video = tmp_path / "deploy-episode-0.mp4"
    assert video.exists() and video.stat().st_size > 1000


def rollout(env, seed, n_steps, action_seed=0):
    rng = np.random.default_rng(action_seed)
    obs, info = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for a in random_actions(rng, n_steps, env.action_space.shape[0], scale=0.3):
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards), info


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_episode_and_pickling(env_id):
    env_a = gym.make(env_id)
    env_b = gym.make(env_id)
    obs_a, rew_a, info_a = rollout(env_a, 7, 30)
    obs_b, rew_b, info_b = rollout(env_b, 7, 30)
    assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b)
    rz = env_a.unwrapped.config.randomization
    if rz.theta_noise_deg > 0.0:  # Formation-v1's defaults draw nothing
        obs_c, _, _ = rollout(env_b, 8, 3)
        assert not np.array_equal(obs_a[0], obs_c[0])  # the randomisation does something
    # an unpickled env continues identically
    env = gym.make(env_id)
    env.reset(seed=3)
    env.step(np.zeros(env.action_space.shape, np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = np.full(env.action_space.shape, 0.2, np.float32)
    r1 = env.step(a)
    r2 = clone.step(a)
    assert np.array_equal(r1[0], r2[0]) and r1[1] == r2[1]


def test_reward_is_the_sum_of_its_terms_and_types_are_plain():
    env = gym.make("TetherGym/HaloDeployment-v1")
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for a in random_actions(rng, 20, 5):
        obs, r, term, trunc, info = env.step(a)
        assert type(r) is float and type(term) is bool and type(trunc) is bool
        assert obs.dtype == np.float32
        terms = [info[f"reward_{t}"] for t in core.REWARD_TERMS]
        assert r == pytest.approx(sum(terms), rel=1e-12, abs=1e-12)
        # v1: each surviving step pays at most quality_budget / horizon (0.5 / 460)
        assert info["reward_alive"] == (0.0 if term else 0.5 / 460)
        assert info["reward_termination"] == (-0.1 if term else 0.0)
        if term or trunc:
            break


def test_info_carries_si_metrics():
    env = gym.make("TetherGym/HaloStationkeeping-v1")
    _, info = env.reset(seed=0, options=NO_NOISE | {"spin_range_nmean": 10.0})
    assert info["tether_length_m"] == pytest.approx([200.0, 200.0])
    # the spin is 10 n at the start, exactly (no perturbation)
    assert info["tether_spin_nmean"] == pytest.approx([10.0, 10.0], rel=1e-12)
    # tension of a 200 m tether spinning at 10 n along x carrying 100 kg, in Hill's field at
    # L2 (U_xx = 1 + 2 c2 = 9, of which 1 is the frame's own rotation, counted in theta' + 1):
    # T = m l n^2 ((theta'+1)^2 + 8) sin^2(phi) = 128 m l n^2 at phi = 85 deg.  The parent
    # is not at L2 but on the Genesis halo, where the Earth's gradient is stronger: 2.6 % more.
    n = 1.99099e-7
    estimate = 100.0 * 200.0 * n**2 * (11.0**2 + 8.0) * np.sin(np.radians(85.0)) ** 2
    assert info["tension_newton"] == pytest.approx([estimate] * 2, rel=0.04)
    assert info["halo_deviation_km"] < 1e-6  # symmetric: the parent is the centre of mass
    f_n = 1e-7  # full thrust along +y for one day: Delta-v = F / m_P * dt
    _, _, _, _, info = env.step(np.array([0, 0, 0, 1, 0], np.float32))
    assert info["thrust_newton"] == pytest.approx(f_n, rel=1e-12)
    assert info["delta_v_m_s"] == pytest.approx(f_n / 100.0 * 86400.0, rel=1e-12)
    assert info["time_days"] == pytest.approx(1.0)


def test_actions_are_clipped_and_bad_actions_raise():
    env = gym.make("TetherGym/HaloDeployment-v1")
    env.reset(seed=0)
    big = env.step(np.array([-5, -5, 0, 3, 0], np.float32))[0]
    env.reset(seed=0)
    one = env.step(np.array([-1, -1, 0, 1, 0], np.float32))[0]
    assert np.array_equal(big, one)
    for bad in ([np.nan, 0, 0, 0, 0], [0, 0, np.inf, 0, 0]):
        with pytest.raises(ValueError, match="NaN or infinite"):
            env.step(np.array(bad, np.float32))
    with pytest.raises(ValueError, match=r"shape \(3,\), expected \(5,\)"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="numeric"):
        env.step("fast")


def test_reset_options_override_randomisation_for_one_episode():
    env = gym.make("TetherGym/HaloDeployment-v1")
    _, info = env.reset(seed=0, options={"spin_range_nmean": 25.0, "theta_rate_noise_nmean": 0.0})
    assert info["tether_spin_nmean"] == pytest.approx([25.0, 25.0], rel=1e-12)
    _, info = env.reset(seed=0)  # back to the scenario's range [28, 32]
    assert 27.0 < info["spin_nmean"] < 33.0
    with pytest.raises(ValueError, match="unknown reset option 'spin'"):
        env.reset(options={"spin": 3.0})
    with pytest.raises(ConfigError, match=r"options\['injection_velocity_m_s'\] = -1.0"):
        env.reset(options={"injection_velocity_m_s": -1.0})


def test_injection_errors_are_drawn_within_their_ranges():
    env = gym.make("TetherGym/HaloStationkeeping-v1")
    for seed in range(5):
        _, info = env.reset(seed=seed, options={"theta_noise_deg": 0.0, "phi_noise_deg": 0.0})
        # +-1 km per axis (plus the parent's ~m offset from the centre of mass)
        assert 0.0 < info["halo_deviation_km"] <= np.sqrt(3.0) + 1e-3
        assert info["halo_velocity_deviation_m_s"] <= np.sqrt(3.0) * 1e-4 * 1.01


def test_truncation_at_the_horizon_and_step_after_end():
    env = gym.make("TetherGym/HaloStationkeeping-v1", horizon_days=5.0)
    env.reset(seed=0)
    flags = [env.step(np.zeros(5, np.float32))[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step(np.zeros(5, np.float32))


def test_termination_reasons():
    # slack: a spin-free formation far from the tidal axis (theta = 90 deg) has no tension
    # (without the tension governor, which would reel in to hold the tension)
    env = gym.make("TetherGym/Formation-v1", spin_nmean=0.0, theta_deg=[90.0, 270.0],
                   phi_deg=90.0, target_spin_nmean=0.0, reel_governor=False)
    env.reset(seed=0)
    *_, term, trunc, info = env.step(np.zeros(5, np.float32))
    assert term and not trunc and info["termination_reason"] == "slack_tether"
    assert info["reward_termination"] == -0.1 and info["reward_alive"] == 0.0
    assert info["is_success"] is False
    assert info["success_failures"].startswith("ended: slack_tether")
    # halo: uncontrolled injection error of 0.5 m/s leaves a 10 km box within days
    env = gym.make("TetherGym/HaloStationkeeping-v1", max_halo_deviation_km=10.0,
                   injection_velocity_m_s=0.5)
    env.reset(seed=0)
    for _ in range(30):
        *_, term, trunc, info = env.step(np.zeros(5, np.float32))
        if term:
            break
    assert info["termination_reason"] == "halo_deviation"
    assert info["halo_deviation_km"] > 10.0
    # collision: two subsatellites at 10 m on nearly the same side
    env = gym.make("TetherGym/Formation-v1", theta_deg=[0.0, 2.0], tether_length_m=100.0,
                   length_schedule=[[0.0, 100.0]], min_separation_m=5.0)
    env.reset(seed=0)
    *_, term, _, info = env.step(np.zeros(5, np.float32))
    assert term and info["termination_reason"] == "subsatellite_collision"
    assert info["min_separation_m"] < 5.0


def test_reel_actuator_tracks_commands_with_bounded_acceleration():
    env = gym.make("TetherGym/HaloDeployment-v1").unwrapped
    env.reset(seed=0)
    accel = env.config.actuators.max_reel_accel_m_s2
    rate = 1e-5  # m/s, reached at the end of the day: l'' = rate/86400 s < the bound
    assert rate / 86400.0 < accel
    a = np.concatenate([env.reel_action([rate, -rate]), np.zeros(3)])
    env.step(a)  # float64 actions are accepted as they are
    expected = 50.0 + 0.5 * rate * 86400.0
    assert env.tether_length_m == pytest.approx([expected, 100.0 - expected], rel=1e-12)
    assert env.tether_rate_m_s == pytest.approx([rate, -rate], rel=1e-12)
    # a command beyond what the bound allows in one day is reached at |l''| = bound
    env.reset(seed=0)
    env.step(np.array([1.0, 0, 0, 0, 0]))
    assert env.tether_rate_m_s[0] == pytest.approx(accel * 86400.0, rel=1e-12)
    # the reel stops at min_tether_length_m = 10 m however hard it is driven in
    for _ in range(30):
        *_, term, _, info = env.step(np.array([-1, -1, 0, 0, 0], np.float32))
        assert not term, info["termination_reason"]
    assert np.all(env.tether_length_m >= 10.0 - 0.5)
    assert np.all(env.tether_length_m < 10.5)


def test_static_tension_at_l2_is_the_closed_form():
    # a static tether along x at the L2 equilibrium: T = m_i l n^2 (1 + 2 c2) = 9 m_i l n^2
    # (Hill's L2, c2 = 4), for the symmetric formation whose parent sits at the centre of mass
    env = gym.make("TetherGym/L2StaticReconfiguration-v1", theta_deg=[0.0, 180.0],
                   phi_deg=90.0)
    _, info = env.reset(seed=0, options=NO_NOISE)
    n = 1.99099e-7
    # (the next order of the tidal expansion, O(l/eps ell) ~ 1e-5, splits the two tethers)
    assert info["tension_newton"] == pytest.approx([9.0 * 100.0 * 10_000.0 * n**2] * 2, rel=2e-5)


def test_bad_render_mode_raises():
    from tether_gym.envs import TetherFormationEnv

    with pytest.raises(ValueError, match="render_mode = 'human'"):
        TetherFormationEnv("halo_deployment", render_mode="human")


def test_final_length_term_is_paid_once_at_the_horizon():
    env = gym.make("TetherGym/HaloDeployment-v1", horizon_days=3.0, final_length_budget=0.5,
                   length_scale_m=1000.0)
    env.reset(seed=0)
    finals = []
    for _ in range(3):
        *_, trunc, info = env.step(np.zeros(5, np.float32))
        finals.append(info["reward_final"])
    assert finals[:2] == [0.0, 0.0] and trunc
    # zero actions keep 50 m: 450 m short of 500 m on both tethers, the whole 450 m leg,
    # against a 1000 m scale: badness min(1, 450/450)/2 + 450/(450 + 1000)/2
    err = np.abs(info["tether_length_m"] - 500.0)
    assert err == pytest.approx([450.0, 450.0], abs=1e-6)
    badness = 0.5 * 1.0 + 0.5 * 450.0 / 1450.0
    assert finals[2] == pytest.approx(0.5 * (1.0 - badness), rel=1e-6)
    assert info["is_success"] is False and "final length" in info["success_failures"]
