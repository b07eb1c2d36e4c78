"""The open-loop laws (Eqs. 26, 27) through the env, and the observation decoder."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tether_gym.agents.base import Policy, decode_observation, observation_decoder, resolve_scenario
from tether_gym.agents.laws import (
    LAWS,
    ConstantLengthPolicy,
    ExponentialLawPolicy,
    LengthLawPolicy,
    LinearLawPolicy,
)
from tether_gym.envs import TetherFormationEnv, core, load_scenario
from tether_gym.envs.observation import (
    OBS_LENGTH_SMALL_M,
    OBS_PER_TETHER,
    T_ERR_SCHED,
    T_ERR_TARGET,
    TETHER_BASE,
)
from tether_gym.physics import units

#: Randomisation off and the paper's 30 n (Sec. IV.C).
NOMINAL = dict(injection_position_km=0.0, injection_velocity_m_s=0.0, theta_noise_deg=0.0,
               phi_noise_deg=0.0, theta_rate_noise_nmean=0.0, phi_rate_noise_nmean=0.0,
               spin_range_nmean=30.0)

#: The paper's exponential laws run 500 <-> 50 m in ln(10)/0.3 tau.
LAW_END_DAYS = 446.18


def fly(env: TetherFormationEnv, policy, seed=0, options=None, until_days=math.inf):
    """Run ``policy`` from a reset; returns (infos, commanded reel rates [m/s], terminated)."""
    obs, info = env.reset(seed=seed, options=options)
    infos, commands = [info], []
    while True:
        action, _ = policy.predict(obs)
        assert action.dtype == np.float32
        assert np.all(action[env.n_tethers:] == 0.0)  # the laws never thrust
        commands.append(action[:env.n_tethers] * env.config.actuators.max_reel_rate_m_s)
        obs, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        if terminated or truncated or info["time_days"] >= until_days:
            return infos, np.array(commands), terminated


def reel_model_length_m(l0_m: float, commands_m_s: np.ndarray, dt_s: float) -> np.ndarray:
    """Lengths at the control instants of a reel whose rate ramps linearly from rest from one
    command to the next (the env's actuator when the acceleration bound does not bind)."""
    c = np.concatenate([[0.0], commands_m_s])
    return l0_m + np.cumsum(0.5 * (c[:-1] + c[1:]) * dt_s)


# ------------------------------------------------------------------------------------------
# decode_observation
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario", ["halo_stationkeeping", "halo_deployment",
                                      "l2_static_reconfiguration"])
def test_decode_observation_inverts_the_scaling_against_the_si_info(scenario):
    env = TetherFormationEnv(scenario, horizon_days=40.0)
    cfg = env.config
    rng = np.random.default_rng(1)
    obs, info = env.reset(seed=3)
    period = core.FormationBatch(cfg, 1).reference.period
    observations, infos = [obs], [info]
    for _ in range(25):
        action = rng.uniform(-0.3, 0.3, env.n_tethers + 3)
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        infos.append(info)
        assert not terminated
    batch = decode_observation(np.array(observations), cfg)  # batched decode, (B, ...)
    assert batch.theta_dot_nmean.shape == (len(observations), cfg.n_tethers)
    assert batch.halo_position_km.shape == (len(observations), 3)
    for k, (o, info) in enumerate(zip(observations, infos, strict=True)):
        d = decode_observation(o, cfg)
        assert d.time_days == pytest.approx(info["time_days"], abs=1e-9)
        assert d.time_days == batch.time_days[k]
        assert d.halo_deviation_km == pytest.approx(info["halo_deviation_km"], rel=1e-5,
                                                    abs=1e-9)
        assert np.linalg.norm(d.halo_velocity_m_s) == pytest.approx(
            info["halo_velocity_deviation_m_s"], rel=1e-5, abs=1e-12)
        np.testing.assert_allclose(d.theta_dot_nmean, info["tether_spin_nmean"], rtol=1e-5,
                                   atol=1e-6)
        np.testing.assert_allclose(d.phi_deviation_deg, info["phi_deviation_deg"], atol=1e-5)
        np.testing.assert_allclose(d.spacing_error_deg, info["spacing_error_deg"], atol=1e-4)
        np.testing.assert_allclose(d.scheduled_length_m, info["scheduled_length_m"], rtol=1e-12)
        np.testing.assert_allclose(d.tether_length_m, info["tether_length_m"], rtol=1e-6)
        np.testing.assert_allclose(d.length_error_schedule_m,
                                   info["tether_length_m"] - info["scheduled_length_m"],
                                   atol=1e-6 * d.tether_length_m.max())
        np.testing.assert_allclose(d.length_rate_m_s, info["tether_rate_m_s"], rtol=1e-6,
                                   atol=1e-12)
        np.testing.assert_allclose(d.tension_newton, info["tension_newton"], rtol=1e-5)
        np.testing.assert_allclose(batch.tether_length_m[k], d.tether_length_m)
        if cfg.orbit.reference == "l2_point":
            assert d.phase_rad == 0.0
        else:
            tau = units.days_to_tau(info["time_days"])
            expected = math.remainder(2.0 * math.pi * tau / period, 2.0 * math.pi)
            assert d.phase_rad == pytest.approx(expected, abs=1e-6)


def test_decode_observation_rejects_a_wrong_size():
    cfg = load_scenario("halo_retrieval")
    with pytest.raises(ValueError, match="expected"):
        decode_observation(np.zeros(5), cfg)


def test_resolve_scenario_accepts_ids_short_names_and_scenario_names():
    assert resolve_scenario("HaloDeployment") == ("TetherGym/HaloDeployment-v1",
                                                  "halo_deployment")
    assert resolve_scenario("TetherGym/HaloRetrieval-v1") == ("TetherGym/HaloRetrieval-v1",
                                                              "halo_retrieval")
    assert resolve_scenario("l2_static_reconfiguration")[0] == \
        "TetherGym/L2StaticReconfiguration-v1"
    with pytest.raises(ValueError, match="unknown scenario 'Halo'.*HaloDeployment"):
        resolve_scenario("Halo")
    # a near miss names the closest spelling; nothing close, no guess
    for typo, meant in (("HaloDeploy", "HaloDeployment"), ("halo_retreival", "halo_retrieval"),
                        ("TetherGym/HaloStationKeeping-v1", "TetherGym/HaloStationkeeping-v1")):
        with pytest.raises(ValueError, match=f"did you mean '{meant}'"):
            resolve_scenario(typo)
    with pytest.raises(ValueError) as exc:
        resolve_scenario("xyz")
    assert "did you mean" not in str(exc.value)
    # the v2 tasks in progress: their preview ids, from the id or the scenario name
    assert resolve_scenario("TetherGymPreview/HaloRetrieval-v2") == \
        ("TetherGymPreview/HaloRetrieval-v2", "halo_retrieval_v2")
    assert resolve_scenario("halo_retrieval_v2")[0] == "TetherGymPreview/HaloRetrieval-v2"


# ------------------------------------------------------------------------------------------
# the laws
# ------------------------------------------------------------------------------------------
def test_law_registry_and_exponents_from_the_waypoints():
    assert set(LAWS) == {"constant", "linear", "exponential"}
    assert all(issubclass(cls, Policy) for cls in LAWS.values())
    # Eq. 27: lambda = ln(l1/l0)/Delta tau, with Delta tau = 446.18 d = ln(10)/0.3 tau
    dep = ExponentialLawPolicy(load_scenario("halo_deployment"))
    ret = ExponentialLawPolicy(load_scenario("halo_retrieval"))
    np.testing.assert_allclose(dep.lam_per_tau(), 0.3, rtol=1e-5)
    np.testing.assert_allclose(ret.lam_per_tau(), -0.3, rtol=1e-5)
    # an explicit |lambda| takes the leg's sign and sets the leg's duration
    fast = ExponentialLawPolicy(load_scenario("halo_retrieval"), lam_per_tau=0.6)
    np.testing.assert_allclose(fast.lam_per_tau(), -0.6)
    np.testing.assert_allclose(fast.t_end, LAW_END_DAYS / 2, rtol=1e-5)
    with pytest.raises(ValueError, match="lam_per_tau"):
        ExponentialLawPolicy(load_scenario("halo_retrieval"), lam_per_tau=-0.3)


def test_predict_takes_one_observation_or_a_batch():
    env = TetherFormationEnv("halo_retrieval")
    obs, _ = env.reset(seed=0)
    batch = np.stack([obs, obs, obs])
    batch[1, -1] = 0.5  # half the horizon left
    batch[2, -1] = 0.0  # the end: after the last waypoint
    for name, cls in LAWS.items():
        policy = cls(env.config)
        single, state = policy.predict(obs, state="s")
        assert state == "s"
        assert single.shape == (5,) and single.dtype == np.float32
        many, _ = policy.predict(batch)
        assert many.shape == (3, 5) and many.dtype == np.float32
        assert np.all(np.abs(many) <= 1.0)
        np.testing.assert_array_equal(many[0], single)
        for row in range(3):
            np.testing.assert_array_equal(policy.predict(batch[row])[0], many[row])
        assert np.all(many[2] == 0.0), name  # the law has ended: reels at rest
        with pytest.raises(ValueError, match="expected"):
            policy.predict(obs[:-1])
    assert np.all(ConstantLengthPolicy(env.config).predict(batch)[0] == 0.0)


def test_linear_law_commands_the_papers_rate_on_the_static_scenario():
    """Eq. 26 at lambda_C = 3e-5 eps*ell*n (= 8.94e-3 m/s): 10 -> 50 km in 51.79 d."""
    env = TetherFormationEnv("l2_static_reconfiguration")
    policy = LinearLawPolicy(env.config)
    paper_rate = 3e-5 * units.VELOCITY_UNIT_M_S
    assert paper_rate == pytest.approx(8.94e-3, rel=1e-3)
    infos, commands, _ = fly(env, policy, until_days=51.0)
    assert len(commands) == 102  # 0.5 d steps
    np.testing.assert_allclose(commands, paper_rate, rtol=2e-4)  # the waypoints round 51.79 d
    # action = rate / max_reel_rate (0.02 m/s)
    assert policy.predict(env.reset(seed=0)[0])[0][0] == pytest.approx(paper_rate / 0.02,
                                                                         rel=2e-4)
    # the tension-governed reel (l'' up to the tidal tension, 9 n^2 l) reaches the rate
    assert 0.0 < infos[-1]["tether_rate_m_s"][0] <= paper_rate * (1.0 + 1e-4)
    # the second leg reels in at the same rate, then the law stops
    obs = env.reset(seed=0)[0]
    h = policy._decoder.horizon_steps
    rates = []
    for t_days in (60.0, 103.0, 104.0, 150.0):
        o = obs.copy()
        o[-1] = 1.0 - t_days / 0.5 / h
        rates.append(policy.commanded_rate_m_s(o[None])[0])
    np.testing.assert_allclose(rates[0], -paper_rate, rtol=2e-4)
    np.testing.assert_allclose(rates[1], -paper_rate, rtol=2e-4)  # 103.25 d < 103.58 d
    np.testing.assert_array_equal(rates[2:], 0.0)


def test_linear_law_with_its_own_rate_waits_at_each_waypoint():
    cfg = load_scenario("l2_static_reconfiguration")
    policy = LinearLawPolicy(cfg, rate_m_s=0.01)
    leg_days = 40_000.0 / 0.01 / 86400.0  # 46.3 d, faster than the schedule's 51.79 d
    np.testing.assert_allclose(policy.t_end[0], leg_days)
    np.testing.assert_allclose(policy.t_start[1], 51.79)  # waits for the next waypoint
    np.testing.assert_allclose(policy.rate_m_s([10.0, 47.0, 52.0]),
                               [[0.01, 0.01], [0.0, 0.0], [-0.01, -0.01]])
    np.testing.assert_allclose(policy.length_m([47.0, 200.0]), [[50_000.0] * 2, [10_000.0] * 2])


def test_length_feedback_gain_adds_a_proportional_correction():
    env = TetherFormationEnv("halo_retrieval")
    obs, _ = env.reset(seed=0, options=NOMINAL)
    open_loop = ExponentialLawPolicy(env.config)
    closed = ExponentialLawPolicy(env.config, length_feedback_gain=0.5)
    o = obs.copy()
    base = TETHER_BASE + OBS_PER_TETHER * 0
    decoded = decode_observation(obs, env.config)
    den = np.arcsinh(observation_decoder(env.config).length_scale_m[0] / OBS_LENGTH_SMALL_M)
    # tether 0 is 2 m longer than the schedule (encoded as the env does: asinh(e / 1 m) / den)
    o[base + T_ERR_SCHED] = np.arcsinh(2.0 / OBS_LENGTH_SMALL_M) / den
    o[base + T_ERR_TARGET] = np.arcsinh((decoded.length_error_target_m[0] + 2.0)
                                        / OBS_LENGTH_SMALL_M) / den
    diff = closed.commanded_rate_m_s(o[None]) - open_loop.commanded_rate_m_s(o[None])
    np.testing.assert_allclose(diff[0], [-0.5 * 2.0 / 86400.0, 0.0], rtol=1e-4, atol=1e-12)


def test_exponential_retrieval_ends_at_50_m_with_the_angular_momentum_spin():
    """Eq. 27, lambda = -0.3: 500 -> 50 m from 30 n (Fig. 12, "about 3000 n")."""
    env = TetherFormationEnv("halo_retrieval")
    dt_s = env.config.task.control_interval_days * 86400.0
    spin_estimate = (30.0 + 1.0) * (500.0 / 50.0) ** 2 - 1.0  # angular momentum: 3099 n
    finals = {}
    for lead in (0.5, 1.0):
        policy = ExponentialLawPolicy(env.config, lead_fraction=lead)
        infos, commands, terminated = fly(env, policy, options=NOMINAL,
                                          until_days=math.ceil(LAW_END_DAYS))
        assert not terminated
        lengths = np.array([i["tether_length_m"][0] for i in infos[1:]])
        # the reel is the linear-ramp actuator: its lengths are the trapezoid of the commands
        np.testing.assert_allclose(lengths, reel_model_length_m(500.0, commands[:, 0], dt_s),
                                   atol=1e-3)
        finals[lead] = infos[-1]
    # default (half-interval lead): the law's end within 0.5 m, the spin within 2 %
    end = finals[0.5]
    assert end["time_days"] == 447.0
    np.testing.assert_allclose(end["tether_length_m"], 50.0, atol=0.5)
    assert end["spin_nmean"] == pytest.approx(spin_estimate, rel=0.02)
    assert end["episode_max_phi_deviation_deg"] < 6.0  # the paper's 90 +- 6 deg
    # commanding the rate at the end of the interval loses the first ramp's l' dt/2 for good
    start_loss_m = 0.3 * 500.0 * units.N_RAD_S * dt_s / 2.0  # 1.29 m
    late = finals[1.0]["tether_length_m"][0]
    assert late - 50.0 == pytest.approx(start_loss_m, abs=0.15)
    assert finals[1.0]["spin_nmean"] < 0.96 * spin_estimate


def test_exponential_deployment_loses_the_spin_then_a_tether_slackens():
    """Eq. 27, lambda = +0.3 from 30 n: the paper's failure (Fig. 11), with v0's reel (no
    tension governor, a symmetric acceleration bound)."""
    env = TetherFormationEnv("halo_deployment", reel_governor=False,
                             max_reel_inward_accel_m_s2=None)
    policy = ExponentialLawPolicy(env.config)
    infos, _, terminated = fly(env, policy, options=NOMINAL)
    assert terminated
    end = infos[-1]
    assert end["termination_reason"] == "slack_tether"
    t_slack = end["time_days"]
    assert 415.0 < t_slack < LAW_END_DAYS  # before the deployment ends (core: ~424 d)
    t_zero = next(i["time_days"] for i in infos if i["spin_nmean"] < 0.0)
    assert 290.0 < t_zero < 305.0  # the physics core: through zero at 297 d
    assert t_zero < t_slack
    assert end["tether_length_m"][0] < 500.0


def test_length_law_policy_is_abstract():
    with pytest.raises(TypeError):
        LengthLawPolicy(load_scenario("halo_retrieval"))  # type: ignore[abstract]


def test_governed_exponential_deployment_stays_taut_but_loses_the_spin():
    """The same law on HaloDeployment-v1: the tension governor keeps both tethers taut (it
    holds the payout back), but the spin is still lost, so the mission fails."""
    env = TetherFormationEnv("halo_deployment")
    policy = ExponentialLawPolicy(env.config)
    infos, _, terminated = fly(env, policy, options=NOMINAL)
    end = infos[-1]
    assert not terminated and end["episode_min_tension_newton"] > 0.0
    assert max(i["governor_engaged"] for i in infos) == 1.0
    assert end["spin_nmean"] < 1.0  # the success floor
    assert end["is_success"] is False and "spin" in end["success_failures"]
