"""The env's spin pump (``actuators.spin_pump``): the tidal pumping law of the classical
controller, in the env, against the pumping gain of :mod:`tether_gym.physics.pumping`."""

from __future__ import annotations

import numpy as np
import pytest

from tether_gym.agents.base import observation_decoder
from tether_gym.envs.config import ConfigError, load_scenario
from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.physics import pumping, units

#: the station-keeping's 200 m pair moved to the L2 point (constant gravity gradient, g = 12),
#: at rest on its schedule, with a target spin far above it: the pump's depth is then
#: spin_pump_depth throughout (until its fade, after the measurement)
_AT_L2 = dict(reference="l2_point", target_spin_nmean=1000.0, spin_range_nmean=None,
              theta_noise_deg=0.0, phi_noise_deg=0.0, theta_rate_noise_nmean=0.0,
              phi_rate_noise_nmean=0.0, injection_position_km=0.0,
              injection_velocity_m_s=0.0, horizon_days=240.0, spin_pump=True,
              spin_pump_closeout_days=50.0, spin_pump_settle_days=40.0,
              governor_spacing_gain=0.0)  # the pump has its own damper


def _gain(depth: float, spin_nmean: float, days: int = 180) -> float:
    """The growth of the pair's mean angular momentum per unit mass, h = l^2 (theta' + 1)
    less its tidal swing 3 l^2 cos(2 theta)/theta' (l in units of 200 m), per tau, fitted
    over ``days`` of action 0 and in units of 6 e (the over-angle rate at L2)."""
    env = TetherFormationVectorEnv(1, scenario="halo_stationkeeping_v2", spin_nmean=spin_nmean,
                                   spin_pump_depth=depth, **_AT_L2)
    obs, _ = env.reset(seed=0)
    decode = observation_decoder(env.config).decode
    t, h = [], []
    action = np.zeros((1, 5), np.float32)
    for _ in range(days):
        obs, _, term, trunc, info = env.step(action)
        assert not (term[0] or trunc[0])
        length = info["tether_length_m"][0] / 200.0
        rate = info["tether_spin_nmean"][0]
        theta = decode(obs).theta_rad[0]
        t.append(info["time_days"][0])
        h.append(np.mean(length**2 * (rate + 1.0 - 3.0 * np.cos(2.0 * theta) / rate)))
    slope = np.polyfit(units.days_to_tau(np.array(t)), np.array(h), 1)[0]
    return slope / (6.0 * depth) if depth > 0 else slope


@pytest.mark.parametrize("spin_nmean, tolerance", [(10.0, 0.05), (5.0, 0.15)])
def test_the_pump_gains_what_the_pumping_law_says(spin_nmean, tolerance):
    """At L2, with e = 0.02, the env's pump adds angular momentum at the first-order rate of
    the rotating pendulum, ``pumping.gain_pendulum`` (2.04 x 6 e per tau at Omega = 11,
    1.91 at 6): measured 2.07 (+1.5 %) and 2.14 (+12 %; the 180 days raise Omega from 6 to
    about 7.5, where the law is 2.00, and the tidal swing removed is its small-swing form).
    At 20 n the 1-day interval samples the 4.5-day cycle of 2 theta coarsely: 1.65 against
    2.04, not tested."""
    got = _gain(0.02, spin_nmean)
    want = pumping.gain_pendulum(spin_nmean + 1.0)
    assert got == pytest.approx(want, rel=tolerance)


def test_without_depth_the_pump_gains_nothing():
    """e = 0: the angular momentum stays put (measured -0.003 in h per tau, against the
    0.12 x 2 that e = 0.02 gains); the tidal torque averages out at constant length."""
    assert abs(_gain(0.0, 5.0)) < 0.02


def test_the_pump_needs_targets_relative_to_the_schedule():
    with pytest.raises(ConfigError, match=r"actuators.spin_pump.*reel_command"):
        load_scenario("halo_deployment", spin_pump=True)
    with pytest.raises(ConfigError, match=r"actuators.spin_pump_settle_days = 50"):
        load_scenario("halo_deployment_v2", spin_pump_settle_days=50.0)
