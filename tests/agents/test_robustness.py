"""agents/robustness.py: the shifts reach the env, and the sensor noise the policy."""

from __future__ import annotations

import numpy as np
import pytest

from tether_gym.agents.evaluate import ObservationNoisePolicy
from tether_gym.agents.robustness import markdown, shifts
from tether_gym.envs.formation_env import TetherFormationEnv
from tether_gym.envs.observation import OBS_PHASE_COS, OBS_PHASE_SIN


@pytest.mark.parametrize("scenario", ["halo_stationkeeping", "halo_retrieval",
                                      "l2_static_reconfiguration"])
def test_each_shift_is_applied_at_reset(scenario):
    env = TetherFormationEnv(scenario)
    cfg = env.config
    table = shifts(cfg)
    assert ("spin -20 %" in table) == (cfg.task.target_spin_nmean > 0)
    for name, (options, noise) in table.items():
        _, info = env.reset(seed=10_000, options=options or None)
        if name == "spin -20 %":
            lo, hi = options["spin_range_nmean"]
            assert lo <= np.mean(info["tether_spin_nmean"]) <= hi + 1.0  # plus theta_rate noise
            assert hi == pytest.approx(0.8 * cfg.randomization.spin_range_nmean[1])
        if name == "mass ratio 0.25":
            mu = env.unwrapped.mass_ratios
            assert np.allclose(mu, 0.25)
        if name == "injection x2":
            assert options["injection_position_km"] == pytest.approx(
                2 * cfg.randomization.injection_position_km or 0.1)
        assert (noise > 0) == name.startswith("obs noise")


class Echo:
    """Returns the observation it was given as its 'action'."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.array(obs), state


def test_observation_noise_is_seeded_per_episode_and_bounded():
    obs = np.full((3, 30), 0.5, dtype=np.float32)
    a = ObservationNoisePolicy(Echo(), 0.5, low=-np.ones(30), high=np.ones(30))
    b = ObservationNoisePolicy(Echo(), 0.5, low=-np.ones(30), high=np.ones(30))
    a.seed_episodes([7, 8, 9])
    b.seed_episodes([7, 8, 9])
    seen_a, _ = a.predict(obs)
    seen_b, _ = b.predict(obs)
    assert np.array_equal(seen_a, seen_b) and np.all(np.abs(seen_a) <= 1.0)
    assert np.std(seen_a) > 0.1  # std 0.5 noise, clipped at 1
    clock = [OBS_PHASE_SIN, OBS_PHASE_COS, 29]  # the phase and the horizon fraction: exact
    assert np.array_equal(seen_a[:, clock], obs[:, clock])
    b.seed_episodes([1, 2, 3])
    assert not np.array_equal(b.predict(obs)[0], seen_a)
    with pytest.raises(ValueError, match="obs_noise"):
        ObservationNoisePolicy(Echo(), -1.0)


def test_markdown_reports_the_change_from_nominal():
    text = markdown({"HaloRetrieval": {"classical": {"nominal": 1.0, "obs noise 0.01": 0.75}}}, 4)
    assert "| `classical` | 100 % | 75 % (-25) |" in text
