"""The unstable-mode coordinate in the observation and info (halo.UnstableMode through the env)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tether_gym.agents.base import observation_decoder
from tether_gym.envs.formation_env import TetherFormationEnv
from tether_gym.envs.observation import OBS_HALO_MODE
from tether_gym.physics import halo, units


@pytest.mark.parametrize("scenario, reference", [
    ("halo_stationkeeping", "genesis_south"), ("l2_static_reconfiguration", None)])
def test_mode_coordinate_grows_at_the_references_rate_without_thrust(scenario, reference):
    """With zero actions the formation's centre of mass follows Hill's flow, so its mode
    coordinate grows as e^{rate t}: the rate of the monodromy (halo) or the saddle sqrt(1 +
    sqrt 28) (L2), computed independently of the env."""
    env = TetherFormationEnv(scenario)
    obs, info = env.reset(seed=4)
    c0 = info["halo_unstable_mode_km"]
    assert abs(c0) > 1e-4
    if reference is None:
        rate = math.sqrt(1.0 + math.sqrt(28.0))
    else:
        orbit = halo.paper_orbit(reference)
        rate = math.log(orbit.largest_eigenvalue) / orbit.period
    dt_days = env.config.task.control_interval_days
    for _ in range(40):
        obs, _, terminated, _, info = env.step(np.zeros(env.action_space.shape))
        assert not terminated
    t = units.days_to_tau(40 * dt_days)
    assert info["halo_unstable_mode_km"] == pytest.approx(c0 * math.exp(rate * t), rel=5e-3)
    # the observation carries it, asinh-scaled like the position deviation
    decoded = observation_decoder(env.config).decode(obs)
    assert float(decoded.halo_mode_km) == pytest.approx(info["halo_unstable_mode_km"], rel=1e-5)
    assert obs[OBS_HALO_MODE] != 0.0
