"""Line-frame actions (agents/line_frame.py): the thrust goes where the classical controller,
an independent implementation of the same aim, fires it; the features are the halo deviation
in that frame."""

from __future__ import annotations

import numpy as np
import pytest

from tether_gym.agents.classical import ClassicalController
from tether_gym.agents.line_frame import LineFrameActions
from tether_gym.envs import TetherFormationEnv


def _states(n_steps: int = 6, seed: int = 2):
    env = TetherFormationEnv(scenario="halo_stationkeeping", horizon_days=30)
    ctrl = ClassicalController(env.config)
    obs, _ = env.reset(seed=seed)
    for _ in range(n_steps):
        action = ctrl.predict(obs[None], deterministic=True)[0][0]
        yield env, obs, action
        obs, *_ = env.step(action)


def test_thrust_is_fired_along_the_line_the_classical_controller_aims_at():
    frame = None
    fired = 0
    for env, obs, action in _states():
        frame = frame or LineFrameActions(env.config)
        thrust = action[2:5].astype(np.float64)
        if np.linalg.norm(thrust) < 1e-6:
            continue
        fired += 1
        aim = frame.aim(obs[None])[0]
        assert np.linalg.norm(aim) == pytest.approx(1.0, rel=1e-12)
        assert np.linalg.norm(np.cross(thrust, aim)) < 1e-5 * np.linalg.norm(thrust)
        # and the line frame's own action maps back onto the same force
        f = float(thrust @ aim)
        env_action = frame.to_env(obs, np.array([action[0], action[1], f]))
        assert np.allclose(env_action[2:5], thrust, atol=1e-6)
        assert np.array_equal(env_action[:2], action[:2])
    assert fired >= 3


def test_features_are_the_deviation_along_and_across_the_aimed_line():
    for env, obs, action in _states(4):
        frame = LineFrameActions(env.config, observe=True)
        f = np.sinh(frame.features(obs[None])[0].astype(np.float64))
        thrust = action[2:5].astype(np.float64)
        if np.linalg.norm(thrust) < 1e-6:
            continue
        along = thrust / np.linalg.norm(thrust)  # the classical aim (up to its sign)
        along = np.sign(along @ frame.aim(obs[None])[0]) * along
        across = np.array([-along[1], along[0], 0.0]) / np.hypot(along[0], along[1])
        d = frame.decoder.decode(obs[None])
        r, v = d.halo_position_km[0], d.halo_velocity_m_s[0]
        assert f[0] == pytest.approx(r @ along, rel=1e-4, abs=1e-6)
        assert f[1] == pytest.approx(r @ across, rel=1e-4, abs=1e-6)
        assert f[2] * 1e-4 == pytest.approx(v @ along, rel=1e-4, abs=1e-10)
        assert f[3] * 1e-4 == pytest.approx(v @ across, rel=1e-4, abs=1e-10)
        assert frame.observation(obs).shape == (obs.shape[0] + 4,)
        assert np.array_equal(frame.observation(obs)[:-4], obs)


def test_line_frame_needs_a_pair():
    from tether_gym.envs import load_scenario

    with pytest.raises(ValueError, match="N = 2"):
        LineFrameActions(load_scenario("formation", sub_masses_kg=[50.0, 50.0, 50.0],
                                       tether_length_m=300.0,
                                       length_schedule=[[0.0, 300.0]]))


def test_project_frame_fires_the_along_line_part_of_the_commanded_thrust():
    """action_frame: project: the env's action with its thrust vector F (clipped to the unit
    ball, as the env clips it) replaced by (F . a) a, a the aimed line; a thrust along the line
    passes unchanged, one across it (in the plane or along z) is not fired; the reels pass."""
    rng = np.random.default_rng(7)
    for env, obs, _ in _states(4):
        frame = LineFrameActions.for_frame(env.config, "project")
        assert frame.action_size == 5
        aim = frame.aim(obs[None])[0]
        across = np.cross(aim, [0.0, 0.0, 1.0])
        across /= np.linalg.norm(across)
        for action in rng.uniform(-1.0, 1.0, (5, 5)):
            out = frame.to_env(obs, action).astype(np.float64)
            force = action[2:] / max(1.0, np.linalg.norm(action[2:]))
            assert np.allclose(out[2:], (force @ aim) * aim, atol=1e-6)
            assert np.array_equal(out[:2], action[:2].astype(np.float32))
        along = np.concatenate([[0.3, -0.2], 0.7 * aim])
        assert np.allclose(frame.to_env(obs, along)[2:], 0.7 * aim, atol=1e-6)
        for off in (across, np.cross(aim, across)):
            assert np.abs(frame.to_env(obs, np.concatenate([[0.0, 0.0], off]))[2:]).max() < 1e-6


def test_project_frame_fires_as_commanded_while_the_line_turns_fast():
    """Beyond line_turn_max_rad per interval the held thrust sweeps across the line (the
    classical controller's rule): the vector is fired as commanded."""
    env = TetherFormationEnv(scenario="halo_stationkeeping", horizon_days=30)
    obs, _ = env.reset(seed=1)
    frame = LineFrameActions(env.config)
    turn = float(abs(frame.decoder.decode(obs[None]).theta_dot_nmean.mean()) * frame.dt_tau)
    slow = LineFrameActions(env.config, project=True, line_turn_max_rad=turn * 2)
    fast = LineFrameActions(env.config, project=True, line_turn_max_rad=turn / 2)
    action = np.array([0.1, 0.1, 0.0, 0.0, 1.0])  # along z: across every in-plane line
    assert np.abs(slow.to_env(obs, action)[2:]).max() < 0.2
    assert np.allclose(fast.to_env(obs, action)[2:], [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="allowed"):
        LineFrameActions.for_frame(env.config, "sideways")


def test_reels_frame_commands_the_reels_and_fires_nothing():
    """action_frame: reels: the agent's N reel actions reach the env unchanged (clipped),
    the thrust components are zero; any N (here a three-tether formation too), and
    observe / project cannot be combined with it."""
    from tether_gym.envs import load_scenario

    three = dict(sub_masses_kg=[50.0, 50.0, 50.0], tether_length_m=300.0,
                 length_schedule=[[0.0, 300.0]])
    for scenario, over, n in (("halo_deployment", {}, 2), ("formation", three, 3)):
        cfg = load_scenario(scenario, **over)
        assert cfg.n_tethers == n
        frame = LineFrameActions.for_frame(cfg, "reels")
        assert frame.action_size == n and frame.n_features == 0
        env = TetherFormationEnv(scenario=scenario, **over)
        obs, _ = env.reset(seed=4)
        a = np.linspace(-1.5, 1.5, n)
        out = frame.to_env(obs, a)
        assert out.shape == (n + 3,) and out.dtype == np.float32
        np.testing.assert_array_equal(out[:n], np.clip(a, -1.0, 1.0).astype(np.float32))
        np.testing.assert_array_equal(out[n:], 0.0)
        assert frame.observation(obs) is not None and frame.observation(obs).shape == obs.shape
    with pytest.raises(ValueError, match="reels_only"):
        LineFrameActions(load_scenario("halo_deployment"), project=True, reels_only=True)


def test_reels_obs_frame_observes_twice_each_tether_angle():
    """action_frame: reels_obs: the reels-only action, and 2 N more observations, sin 2 theta_i
    then cos 2 theta_i, which the double-angle identities give from the env's own
    sin theta_i, cos theta_i (2 s c and c^2 - s^2); N = 2 and 3.  The training VecEnv with
    this frame: tests/test_train.py (slow)."""
    from tether_gym.envs import load_scenario
    from tether_gym.envs.observation import OBS_PER_TETHER as K
    from tether_gym.envs.observation import T_COS, T_SIN, TETHER_BASE, observation_size

    three = dict(sub_masses_kg=[50.0, 50.0, 50.0], tether_length_m=300.0,
                 length_schedule=[[0.0, 300.0]])
    for scenario, over, n in (("halo_deployment", {}, 2), ("formation", three, 3)):
        cfg = load_scenario(scenario, **over)
        frame = LineFrameActions.for_frame(cfg, "reels_obs")
        assert frame.action_size == n and frame.n_features == 2 * n
        env = TetherFormationEnv(scenario=scenario, **over)
        obs, _ = env.reset(seed=7)
        for _ in range(3):
            x = frame.observation(obs)
            assert x.dtype == np.float32 and x.shape == (observation_size(n) + 2 * n,)
            np.testing.assert_array_equal(x[:obs.size], obs)
            base = TETHER_BASE
            s = obs[base + T_SIN + K * np.arange(n)].astype(np.float64)
            c = obs[base + T_COS + K * np.arange(n)].astype(np.float64)
            np.testing.assert_allclose(x[-2 * n:-n], 2 * s * c, atol=2e-6)
            np.testing.assert_allclose(x[-n:], c * c - s * s, atol=2e-6)
            # reels only: the thrust is zero whatever the action
            out = frame.to_env(obs, np.full(n, 0.3))
            np.testing.assert_array_equal(out[n:], 0.0)
            obs, *_ = env.step(out)
