"""Reel actions as rate changes (agents/reel_delta.py): the map, its reach, and what it does
to exploration noise on the static round trip."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_gym.agents.reel_delta import ReelDeltaActions, ReelPaceActions, reel_actions
from tether_gym.envs import core, load_scenario
from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.physics import units

TASK = "l2_static_reconfiguration"


def _rest_tension_m_s2(venv: TetherFormationVectorEnv) -> np.ndarray:
    """(B, N) tension per unit mass the core computes with l'' = 0 and no thrust, from the
    batch's state (an independent route to the map's estimate T/m + a)."""
    batch = venv._batch
    st = batch.state
    n = st.l.shape[1]
    out = np.empty_like(st.l)
    for b in range(st.l.shape[0]):
        tens = np.empty(n)
        status = core._tensions_now(st.y[b].copy(), st.l[b].copy(), st.ld[b].copy(), st.mu[b],
                                    batch.model, tens, np.zeros(3), np.zeros((n, 3)))
        assert status == 0
        out[b] = units.nd_to_m_s2(tens)
    return out


def test_zero_holds_the_observed_rate_and_the_reach_is_the_tension_at_rest():
    """r = 0 commands the rate the reel has; r = +-1 changes it by the tension the tether
    would carry at l'' = 0 times dt, which the map estimates as T/m + a from the observation
    and its memory of the last rate: checked against the core's own tension with l'' = 0."""
    venv = TetherFormationVectorEnv(4, scenario=TASK, autoreset_mode=AutoresetMode.DISABLED)
    cfg = venv.config
    reel = ReelDeltaActions(cfg)
    dec = reel.decoder
    obs, _ = venv.reset(seed=11)
    rng = np.random.default_rng(0)
    for k in range(6):
        actions = np.zeros((4, 5))
        actions[:, :2] = rng.uniform(-1.0, 1.0, (4, 2))
        if k == 0:
            actions[:, :2] = 0.0
        rest = _rest_tension_m_s2(venv)
        rate = dec.decode(obs).length_rate_m_s
        probe = ReelDeltaActions(cfg)  # the same state history, to read the reach
        probe._prev = None if reel._prev is None else reel._prev.copy()
        out_reach, in_reach = probe.reach(obs)
        env_actions = reel.to_env(obs, actions).astype(np.float64)
        np.testing.assert_allclose(out_reach, in_reach)  # symmetric by default
        # to the float32 observation's precision
        np.testing.assert_allclose(out_reach / reel.dt_s, np.clip(rest, reel.accel_min,
                                                                 reel.accel_max), rtol=1e-6)
        expected = np.clip(rate + actions[:, :2] * out_reach, -reel.vmax, reel.vmax)
        np.testing.assert_allclose(env_actions[:, :2] * reel.vmax, expected, rtol=1e-5,
                                   atol=1e-9 * reel.vmax)
        if k == 0:  # r = 0: the observed rate (at rest after the reset)
            np.testing.assert_allclose(env_actions[:, :2], rate / reel.vmax, atol=1e-7)
        np.testing.assert_array_equal(env_actions[:, 2:], actions[:, 2:])
        obs, *_ = venv.step(env_actions)


def test_a_new_episode_starts_from_rest():
    """The memory of the last rates is not carried into a new episode (the horizon fraction
    left is 1 in an episode's first observation)."""
    venv = TetherFormationVectorEnv(2, scenario=TASK, autoreset_mode=AutoresetMode.DISABLED)
    reel = ReelDeltaActions(venv.config)
    obs, _ = venv.reset(seed=3)
    obs, *_ = venv.step(reel.to_env(obs, np.tile([1.0, 1.0, 0, 0, 0], (2, 1))))
    reel.to_env(obs, np.zeros((2, 5)))  # remembers a rate > 0
    obs, _ = venv.reset(seed=3)
    fresh = ReelDeltaActions(venv.config)
    np.testing.assert_array_equal(reel.reach(obs)[0], fresh.reach(obs)[0])
    # SB3's episode_start flag does the same for a row whose clock is not at its start
    obs, *_ = venv.step(reel.to_env(obs, np.tile([1.0, 1.0, 0, 0, 0], (2, 1))))
    remembered = ReelDeltaActions(venv.config)
    remembered._prev = np.zeros((2, 2))  # as if the last rates were 0: a = l'/dt > 0
    flagged = remembered.reach(obs, episode_start=np.array([True, False]))[0]
    unflagged = ReelDeltaActions(venv.config)
    unflagged._prev = np.zeros((2, 2))
    plain = unflagged.reach(obs)[0]
    np.testing.assert_array_equal(flagged[0], ReelDeltaActions(venv.config).reach(obs)[0][0])
    np.testing.assert_array_equal(flagged[1], plain[1])
    assert not np.allclose(flagged[0], plain[0])


def _mean_length_under_reel_noise(scenario, reel_map, steps, seed, noise_seed, **overrides):
    """Mean tether length [m] after ``steps`` intervals of Gaussian reel noise of std 0.37
    (PPO's initial std) and no thrust, 16 episodes from ``seed``, the actions passed through
    ``reel_map(cfg)`` (None: the env's rate commands); no episode may end early."""
    venv = TetherFormationVectorEnv(16, scenario=scenario,
                                    autoreset_mode=AutoresetMode.DISABLED, **overrides)
    reel = None if reel_map is None else reel_map(venv.config)
    obs, _ = venv.reset(seed=seed)
    rng = np.random.default_rng(noise_seed)
    for _ in range(steps):
        a = np.zeros((16, 5))
        a[:, :2] = 0.37 * rng.standard_normal((16, 2))
        if reel is not None:
            a = reel.to_env(obs, a)
        obs, _, terminated, truncated, info = venv.step(np.clip(a, -1.0, 1.0))
        assert not (terminated | truncated).any()
    return float(np.mean(info["tether_length_m"]))


def test_zero_mean_noise_does_not_ratchet_the_static_tethers_inward():
    """Gaussian reel noise of std 0.37 (PPO's initial std) for 50 days from 10 km, 16
    episodes: with rate commands and the reel's hardware limit on reel-ins (300 x faster than
    the tension-limited payout) the tethers are reeled in to a few km (2.2 km); the task's
    reel-in pace (the governor, on in the env) and the symmetric rate-change map (on the
    agent's side) each keep the mean length within 10 % of 10 km (10.2 and 9.8 km)."""
    unpaced = {"governor_reel_in_pace": None}
    means = {"rate": _mean_length_under_reel_noise(TASK, None, 100, 100, 1, **unpaced),
             "paced": _mean_length_under_reel_noise(TASK, None, 100, 100, 1),
             "delta": _mean_length_under_reel_noise(TASK, ReelDeltaActions, 100, 100, 1,
                                                    **unpaced)}
    assert means["rate"] < 5000.0
    assert means["paced"] == pytest.approx(10_000.0, rel=0.1)
    assert means["delta"] == pytest.approx(10_000.0, rel=0.1)


def test_bad_settings_name_the_field():
    cfg = load_scenario(TASK)
    with pytest.raises(ValueError, match="reel_delta_scale"):
        ReelDeltaActions(cfg, scale=0.0)
    with pytest.raises(ValueError, match="reel_delta_inward"):
        ReelDeltaActions(cfg, inward=0.5)


class _ClassicalThroughTheMap:
    """The classical controller's rate commands, each turned into the rate-change action
    that asks for it (clipped to +-1), flown through the map: what the map lets a policy do."""

    def __init__(self, cfg, inward):
        from tether_gym.agents.classical import ClassicalController

        self.base = ClassicalController(cfg)
        self.reel = ReelDeltaActions(cfg, inward=inward)
        self.probe = ReelDeltaActions(cfg, inward=inward)  # the same state, to read the reach

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        a = np.array(self.base.predict(obs)[0], dtype=np.float64)
        out_reach, in_reach = self.probe.reach(obs)
        n = self.reel.n
        change = (a[:, :n] - np.atleast_2d(obs)[:, self.reel.rate_index]) * self.reel.vmax
        a[:, :n] = np.clip(np.where(change < 0.0, change / in_reach, change / out_reach),
                           -1.0, 1.0)
        return self.reel.to_env(obs, a), state


@pytest.mark.parametrize(("inward", "success"), [(3.0, 1.0), (1.0, 0.0)])
def test_the_classical_plan_fits_an_inward_reach_of_three(inward, success):
    """The static round trip stays winnable through the map with reel_delta_inward = 3: the
    classical controller, its commands limited to the map's reach, succeeds on every one of 8
    validation seeds; with the symmetric reach its payout brake at 45 km (-0.0127 m/s in one
    interval) is too slow and it misses the waypoint on all of them."""
    from tether_gym.agents.evaluate import run_policy_batch

    venv = TetherFormationVectorEnv(8, scenario=TASK, autoreset_mode=AutoresetMode.DISABLED)
    ev = run_policy_batch(_ClassicalThroughTheMap(venv.config, inward), venv, 5000)
    assert np.mean([e.success for e in ev.episodes]) == success


def test_observations_with_appended_features_are_read_as_the_envs():
    """Under a line_obs frame the wrapper sees the env's observation plus 4 features: the map
    reads the env's part and gives the same actions."""
    venv = TetherFormationVectorEnv(2, scenario=TASK, autoreset_mode=AutoresetMode.DISABLED)
    obs, _ = venv.reset(seed=8)
    a = np.tile([0.5, -0.5, 0.1, 0.0, 0.0], (2, 1))
    plain = ReelDeltaActions(venv.config).to_env(obs, a)
    extended = np.concatenate([obs, np.ones((2, 4), dtype=obs.dtype)], axis=1)
    np.testing.assert_array_equal(ReelDeltaActions(venv.config).to_env(extended, a), plain)


# --- reel_action: paced (rate commands with the reel-in pace on the agent's side) ---------

def test_paced_reel_in_is_floored_at_the_pace_of_the_rest_tension():
    """A reel command c passes unless it asks a reel-in to speed up by more than pace x the
    tension the tether would carry at l'' = 0 x dt: then it is raised to
    min(l', 0) - pace x T_rest/m x dt, with T_rest from the core's own tension with l'' = 0
    (an independent route to the map's estimate); payouts and thrusts pass unchanged."""
    venv = TetherFormationVectorEnv(4, scenario="halo_deployment",
                                    autoreset_mode=AutoresetMode.DISABLED)
    reel = ReelPaceActions(venv.config, pace=0.5)
    obs, _ = venv.reset(seed=21)
    rng = np.random.default_rng(2)
    raised = 0
    for _ in range(8):
        actions = np.zeros((4, 5))
        actions[:, :2] = rng.uniform(-1.0, 1.0, (4, 2))
        actions[:, 2:] = rng.uniform(-0.1, 0.1, (4, 3))
        rest = np.clip(_rest_tension_m_s2(venv), reel.accel_min, reel.accel_max)
        rate = reel.decoder.decode(obs).length_rate_m_s
        env_actions = reel.to_env(obs, actions).astype(np.float64)
        floor = np.minimum(rate, 0.0) - 0.5 * rest * reel.dt_s
        expected = np.clip(np.maximum(actions[:, :2] * reel.vmax, floor), -reel.vmax,
                           reel.vmax)
        np.testing.assert_allclose(env_actions[:, :2] * reel.vmax, expected, rtol=1e-5,
                                   atol=1e-9 * reel.vmax)
        np.testing.assert_allclose(env_actions[:, 2:], actions[:, 2:], rtol=1e-6)
        raised += int(np.sum(expected > actions[:, :2] * reel.vmax + 1e-12))
        obs, *_ = venv.step(env_actions)
    assert raised > 0  # the floor was exercised, not only passed through


def test_the_agents_pace_flies_as_the_envs_own_pace():
    """On L2StaticReconfiguration, whose governor paces reel-ins in the env (0.5): random
    common reel commands flown raw and flown through the agent-side map with the same pace
    give the same reel accelerations: to 1e-3 on at least 98 % of the (step, episode,
    tether) entries and within 10 % on all (measured: 6 of 480 beyond 1e-3, at most 5.4 %,
    all in the episode farthest from collinear, spacing error 3.7 deg).  The env's governor
    takes the rest tension as T/m + l'', the map as T/m plus the recoil-corrected A^-1 l''
    that test_zero_holds_the_observed_rate_... checks against the core; they agree when the
    tethers are collinear and reel alike."""
    accels = []
    for mapped in (False, True):
        venv = TetherFormationVectorEnv(8, scenario=TASK, autoreset_mode=AutoresetMode.DISABLED)
        reel = ReelPaceActions(venv.config, pace=0.5)
        obs, _ = venv.reset(seed=31)
        rng = np.random.default_rng(3)
        rows = []
        for _ in range(30):
            a = np.zeros((8, 5))
            a[:, :2] = rng.uniform(-1.0, 1.0, (8, 1))
            if mapped:
                a = reel.to_env(obs, a)
            obs, _, _, _, info = venv.step(a.astype(np.float32))
            rows.append(np.array(info["reel_accel_m_s2"]))
        accels.append(np.array(rows))
    raw, mapped = accels
    assert np.min(raw) < -1e-9  # reel-ins were commanded and paced
    scale = np.max(np.abs(raw))
    close = np.abs(mapped - raw) <= 1e-3 * np.abs(raw) + 1e-3 * scale
    assert close.mean() >= 0.98, close.mean()
    np.testing.assert_allclose(mapped, raw, rtol=0.1, atol=1e-3 * scale)


def test_zero_mean_noise_on_paced_rate_commands_holds_the_deployment_length():
    """HaloDeployment (no pace in the env): Gaussian reel noise of std 0.37 for 120 days from
    50 m, 16 episodes, no thrust.  Raw rate commands follow the noise inward at the reel's
    hardware limit (5000 x the 2e-10 m/s^2 payout bound) and ratchet the tethers to near the
    10 m floor; through the paced map the rate tracks the commands' mean and the mean length
    stays near 50 m (measured: 13.5 m and 45.7 m)."""
    def paced(cfg):
        return ReelPaceActions(cfg, pace=0.5)

    means = {mode: _mean_length_under_reel_noise("halo_deployment", reel, 120, 5000, 0)
             for mode, reel in (("rate", None), ("paced", paced))}
    assert means["rate"] < 20.0
    assert means["paced"] == pytest.approx(50.0, rel=0.2)


def test_paced_settings_name_the_field():
    cfg = load_scenario(TASK)
    for bad in (0.0, -1.0, float("nan"), 2000.0):
        with pytest.raises(ValueError, match=r"reel_in_pace .*allowed \(0, 1000\]"):
            ReelPaceActions(cfg, pace=bad)
    with pytest.raises(ValueError, match="reel_action = 'bogus': allowed 'rate', 'delta', "
                                         "'paced'"):
        reel_actions(cfg, "bogus")
    assert reel_actions(cfg, "rate") is None
    assert type(reel_actions(cfg, "paced", pace=2.0)) is ReelPaceActions
