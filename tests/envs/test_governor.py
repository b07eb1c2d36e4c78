"""The tension governor (issue 10, part 4): random and bang-bang reel actions with zero thrust,
100 episodes per task, must not end in ``slack_tether``.

Measured (docs/environments.md, "The tension governor"): on the halo tasks neither uniform
random nor bang-bang reels slacken a tether. Bang-bang reels did on 8-10 % of the deployment
and retrieval episodes with the tension margin alone (one tether at its floor, the other 3-12x
longer); the governor's length-spread limit (``governor_max_length_ratio: 1.5``) removed
them (``test_length_spread_limit_cures_the_bang_bang_slack`` keeps the comparison). The
static round trip still slackens in 43-44 % of its random and bang-bang episodes (tethers
tumbling at the 1 km floor after fast reel-ins; the spread limit does not help there): the
issue's goal, not met. Those cases are marked ``xfail(strict=True)``, so the test fails if
they start passing unnoticed, and the goal is not lowered.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_gym.envs.vector_env import TetherFormationVectorEnv

EPISODES = 100

NOT_MET = pytest.mark.xfail(strict=True, reason="issue 10 part 4 goal not met: see docs")


def end_reasons(scenario: str, mode: str, seed: int = 0, **overrides) -> collections.Counter:
    venv = TetherFormationVectorEnv(EPISODES, scenario=scenario,
                                    autoreset_mode=AutoresetMode.DISABLED, **overrides)
    rng = np.random.default_rng(seed)
    venv.reset(seed=seed)
    n = venv.n_tethers
    done = np.zeros(EPISODES, dtype=bool)
    reasons: list[str] = [""] * EPISODES
    governed = 0.0
    while not done.all():
        a = np.zeros((EPISODES, n + 3))
        if mode == "random":
            a[:, :n] = rng.uniform(-1.0, 1.0, (EPISODES, n))
        else:
            a[:, :n] = rng.choice([-1.0, 1.0], (EPISODES, n))
        _, _, term, trunc, info = venv.step(a)
        governed += float(info["governor_engaged"][~done].sum())
        for i in np.flatnonzero((term | trunc) & ~done):
            reasons[i] = info["termination_reason"][i] or "truncated"
        done |= term | trunc
    out = collections.Counter(reasons)
    out["governed steps"] = int(governed)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("scenario, mode", [
    ("halo_stationkeeping", "random"),
    ("halo_deployment", "random"),
    ("halo_retrieval", "random"),
    ("halo_stationkeeping", "bang"),
    ("halo_deployment", "bang"),
    ("halo_retrieval", "bang"),
    pytest.param("l2_static_reconfiguration", "random", marks=NOT_MET),
    pytest.param("l2_static_reconfiguration", "bang", marks=NOT_MET),
])
def test_no_slack_under_random_reels(scenario, mode):
    reasons = end_reasons(scenario, mode)
    assert reasons["slack_tether"] == 0, reasons


@pytest.mark.slow
def test_length_spread_limit_cures_the_bang_bang_slack():
    """Without the spread limit the tension margin alone leaves bang-bang slack on the
    deployment (8 of 100 episodes measured); with it, none (the test above)."""
    reasons = end_reasons("halo_deployment", "bang", governor_max_length_ratio=None)
    assert reasons["slack_tether"] >= 3, reasons


def test_length_spread_limit_holds_the_reels():
    """A formation at the 1.5 ratio: the long tether's payout and the short one's reel-in are
    refused (each reel brakes to rest, within the inward limit), the reverse is allowed."""
    from tether_gym.envs.formation_env import TetherFormationEnv

    def rates(lengths, action):
        env = TetherFormationEnv(scenario="halo_deployment", tether_length_m=lengths,
                                 length_schedule=[[0.0, lengths]])
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([*action, 0.0, 0.0, 0.0], np.float32))
        return info["tether_rate_m_s"], info["tether_length_m"]

    vmax = 1e-4  # halo_deployment's max_reel_rate_m_s
    rate, length = rates([90.0, 60.0], [1.0, -1.0])  # 90/60 = 1.5: both refused
    assert rate[0] <= 0.0 and rate[1] >= 0.0, rate
    assert length[0] <= 90.0 + 1e-9 and length[1] >= 60.0 - 1e-9, length
    rate, length = rates([90.0, 60.0], [-1.0, 1.0])  # toward each other: allowed
    assert rate[0] == pytest.approx(-vmax) and rate[1] > 0.0, rate
    rate, _ = rates([80.0, 60.0], [1.0, -1.0])  # 80/60 < 1.5: allowed
    assert rate[0] > 0.0 and rate[1] == pytest.approx(-vmax), rate


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["random", "bang"])
def test_reel_in_pace_keeps_the_static_round_trip_taut(mode):
    """With ``governor_reel_in_pace: 1`` a reel-in speeds up no faster than the tension could
    brake it, and the static round trip's random and bang-bang reels slacken nothing (43-44 %
    without it). It is off in the task: the classical controller's plan then ends 1-2 km
    short of its final 10 km (docs/environments.md)."""
    reasons = end_reasons("l2_static_reconfiguration", mode, governor_reel_in_pace=1.0)
    assert reasons["slack_tether"] == 0 and reasons["subsatellite_collision"] == 0, reasons


def test_reel_in_pace_is_the_static_tension():
    """From rest at the static equilibrium, a full reel-in command speeds the reel up by the
    tension-safe acceleration x dt: the static tension per unit mass 9 n^2 l (U_xx = 9 at
    L2, docs/physics.md) x 0.5 d at 10 km, 1.54e-4 m/s, times the pace."""
    from tether_gym.envs.formation_env import TetherFormationEnv
    from tether_gym.physics import units

    def rate(**kw):
        env = TetherFormationEnv(scenario="l2_static_reconfiguration", theta_noise_deg=0.0,
                                 phi_noise_deg=0.0, phi_deg=[90.0, 90.0],
                                 theta_deg=[0.0, 180.0], **kw)
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([-1.0, -1.0, 0.0, 0.0, 0.0], np.float32))
        return info["tether_rate_m_s"]

    dt_s = 0.5 * 86400.0
    expected = -9.0 * units.N_RAD_S**2 * 10_000.0 * dt_s
    assert rate(governor_reel_in_pace=1.0) == pytest.approx([expected] * 2, rel=0.02)
    assert rate(governor_reel_in_pace=2.0) == pytest.approx([2 * expected] * 2, rel=0.02)
    # off: the hardware's 1e-6 m/s^2, held back only by the braking curve toward the floor
    assert np.all(rate() < 5 * expected)
