"""Solar radiation pressure in the env (issue 14, parts 3-4): off by default, exact where it
must be, and the shipped SRP scenario."""

from __future__ import annotations

import numpy as np
import pytest

from tether_gym.envs import load_scenario
from tether_gym.envs.formation_env import TetherFormationEnv


def run(steps=5, **overrides):
    env = TetherFormationEnv(scenario="halo_stationkeeping", **overrides)
    env.reset(seed=3)
    out = []
    for _ in range(steps):
        *_, info = env.step(np.zeros(5, np.float32))
        out.append(info)
    return out


def test_srp_is_off_in_every_paper_scenario():
    for name in ("halo_stationkeeping", "halo_deployment", "halo_retrieval",
                 "l2_static_reconfiguration"):
        assert load_scenario(name).srp.srp_enabled is False


def test_equal_area_to_mass_srp_leaves_the_tethers_alone():
    """Every body at the same a: with the mean applied the whole formation accelerates (the
    parent leaves the SRP-free halo) but the tethers do exactly what they did without SRP;
    without the mean nothing acts."""
    base = run()
    mean = run(srp_enabled=True, srp_include_mean=True)
    diff = run(srp_enabled=True)
    for b, m, d in zip(base, mean, diff, strict=True):
        # with the mean the parent drifts a few km off the halo, where the gravity gradient
        # differs by ~ drift / 1.5e6 km: the tethers agree to that level (exact at one state:
        # tests/physics/test_srp.py)
        np.testing.assert_allclose(m["tension_newton"], b["tension_newton"], rtol=1e-5)
        np.testing.assert_allclose(m["tether_spin_nmean"], b["tether_spin_nmean"], rtol=1e-5)
        np.testing.assert_allclose(d["tension_newton"], b["tension_newton"], rtol=1e-9)
        np.testing.assert_allclose(d["halo_deviation_km"], b["halo_deviation_km"], rtol=1e-6)
    # 5.8e-8 m/s^2 for 5 days: ~ a t^2 / 2 = 5 km off the reference
    assert mean[-1]["halo_deviation_km"] > 10 * base[-1]["halo_deviation_km"]
    assert mean[-1]["halo_deviation_km"] == pytest.approx(0.5 * 5.79e-8 * (5 * 86400.0) ** 2
                                                          / 1e3, rel=0.3)


def test_a_differential_srp_unloads_the_sunward_tether_by_the_closed_form():
    """Subsatellite 2 (theta = 180 deg: sunward) with 10 % more area: its tension falls by about
    m_2 (a_2 - a_bar) = 100 kg x 0.1 a x 2/3 at the start (physics.srp.tension_change)."""
    base = TetherFormationEnv(scenario="halo_stationkeeping", theta_noise_deg=0.0,
                              phi_noise_deg=0.0, theta_rate_noise_nmean=0.0,
                              phi_rate_noise_nmean=0.0)
    pushed = TetherFormationEnv(scenario="halo_stationkeeping", theta_noise_deg=0.0,
                                phi_noise_deg=0.0, theta_rate_noise_nmean=0.0,
                                phi_rate_noise_nmean=0.0, srp_enabled=True,
                                sub_areas_m2=[1.0, 1.1])
    _, i0 = base.reset(seed=0)
    _, i1 = pushed.reset(seed=0)
    from tether_gym.physics import srp
    a = float(srp.accelerations_m_s2(1.0, 100.0, 1.3))
    expected = 100.0 * (0.1 * a) * (2.0 / 3.0) * np.sin(np.radians(95.0))
    change = i1["tension_newton"] - i0["tension_newton"]
    assert change[1] == pytest.approx(-expected, rel=0.02)
    assert change[0] == pytest.approx(-100.0 * (0.1 * a / 3.0) * np.sin(np.radians(85.0)),
                                      rel=0.02)


def test_srp_scenario_draws_its_areas_per_episode():
    env = TetherFormationEnv(scenario="halo_stationkeeping_srp")
    assert env.config.srp.srp_enabled and env.config.randomization.srp_area_spread == 0.001
    draws = []
    for seed in (0, 1, 0):
        _, info = env.reset(seed=seed)
        draws.append(info["tension_newton"].copy())
    np.testing.assert_array_equal(draws[0], draws[2])
    assert not np.array_equal(draws[0], draws[1])
