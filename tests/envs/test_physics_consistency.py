"""The env's physics is the physics core's: the paper's law flown through actions."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from tether_gym.physics import eom, halo, integrate, laws, units

from .conftest import NO_NOISE


def fly_law(env, law, n_steps):
    """Command each interval the law's rate at its end, plus a gentle length correction."""
    dt_days = env.config.task.control_interval_days
    dt_s = dt_days * 86400.0
    info = None
    for k in range(n_steps):
        t_now = units.days_to_tau(k * dt_days)
        t_next = units.days_to_tau((k + 1) * dt_days)
        rate = units.nd_to_m_s(law.evaluate(t_next)[1])
        error_m = units.nd_to_m(law.evaluate(t_now)[0]) - env.tether_length_m
        action = np.concatenate([env.reel_action(rate + 0.5 * error_m / dt_s), np.zeros(3)])
        _, _, term, trunc, info = env.step(action)
        assert not term, info["termination_reason"]
    return info


def core_run(law, t_days):
    orbit = halo.paper_orbit("genesis_south")
    q = np.concatenate([orbit.initial_state[:3], [0.0, math.pi], np.radians([85.0, 95.0])])
    qd = np.concatenate([orbit.initial_state[3:], [30.0, 30.0], [0.0, 0.0]])
    t_end = units.days_to_tau(t_days)
    run = integrate.propagate_fast(eom.pack_state(q, qd), (0.0, t_end), law, np.full(2, 1 / 3),
                                   t_eval=[0.0, t_end])
    _, qdot = eom.unpack_state(run.y[-1])
    return run, qdot


def test_exponential_retrieval_through_actions_matches_the_prescribed_law_run():
    """Eq. 27 with lambda_e = -0.3 (500 -> 50 m, 30 n, southern Genesis halo, no thrust)."""
    env = gym.make("TetherGym/HaloRetrieval-v1").unwrapped
    _, info0 = env.reset(seed=0, options=NO_NOISE | {"spin_range_nmean": 30.0})
    assert info0["tether_spin_nmean"] == pytest.approx([30.0, 30.0], rel=1e-12)
    law = laws.ExponentialLaw(np.full(2, units.m_to_nd(500.0)), -0.3,
                              np.full(2, units.m_to_nd(50.0)))
    t_switch_days = units.tau_to_days(law.switch_times()[-1])  # 446.18 d
    n_steps = math.ceil(t_switch_days)  # first control instant after the law ends
    info = fly_law(env, law, n_steps)
    _, qdot = core_run(law, n_steps * env.config.task.control_interval_days)
    spin_core = float(np.mean(qdot[3:5]))
    # the spin rises ~100-fold (angular momentum: (30 + 1) (500/50)^2 - 1 = 3099 n) ...
    assert 2900.0 < spin_core < 3200.0
    # ... and the env, flying the law through its reel actuator, agrees within 1 %
    assert info["spin_nmean"] == pytest.approx(spin_core, rel=0.01)
    # the reels stop one interval after the law does (their rate ramps over a day): ~8 cm short
    assert info["tether_length_m"] == pytest.approx([50.0, 50.0], abs=0.1)
    assert info["delta_v_m_s"] == 0.0


def test_constant_length_stationkeeping_matches_the_core_run_closely():
    """No reel motion, no thrust: the env's states are the core propagator's."""
    env = gym.make("TetherGym/HaloStationkeeping-v1").unwrapped
    env.reset(seed=0, options=NO_NOISE | {"spin_range_nmean": 10.0})
    y0 = env.state
    for _ in range(60):
        env.step(np.zeros(5))
    law = laws.ConstantLength(np.full(2, units.m_to_nd(200.0)))
    t_end = units.days_to_tau(60.0)
    run = integrate.propagate_fast(y0, (0.0, t_end), law, np.full(2, 1 / 3), rtol=1e-12,
                                   atol=1e-15, t_eval=[0.0, t_end])
    # positions within metres after 60 days (2.5 e-foldings of the halo's unstable mode)
    err_m = np.abs(env.state[:3] - run.y[-1, :3]).max() * units.LENGTH_UNIT_M
    assert err_m < 10.0
    # tether directions within 1e-6 rad
    assert np.abs(env.state[6:] - run.y[-1, 6:]).max() < 1e-6
