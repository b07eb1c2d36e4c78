"""The tension governor (issue 10, part 4): random and bang-bang reel actions with zero thrust,
100 episodes per task, must not end in ``slack_tether``.

Measured (docs/environments.md, "The tension governor"): on the halo tasks neither uniform
random nor bang-bang reels slacken a tether. Bang-bang reels did on 8-10 % of the deployment
and retrieval episodes with the tension margin alone (one tether at its floor, the other 3-12x
longer); the governor's length-spread limit (``governor_max_length_ratio: 1.5``) removed
them (``test_length_spread_limit_cures_the_bang_bang_slack`` keeps the comparison). The
static round trip slackened in 43-44 % of its random and bang-bang episodes (tethers
ratcheted down to the 1 km floor by reel-ins 300x faster than payouts, tumbling there); its
reel-in pace (``governor_reel_in_pace: 0.5``) removed them
(``test_without_the_pace_the_static_round_trip_slackens`` keeps the comparison).
"""

from __future__ import annotations

import collections

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_gym.envs.vector_env import TetherFormationVectorEnv

EPISODES = 100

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
    ("l2_static_reconfiguration", "random"),
    ("l2_static_reconfiguration", "bang"),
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
def test_without_the_pace_the_static_round_trip_slackens():
    """With the reel's hardware limit on reel-ins (and the braking curve at the floor's
    tension) random reels slacken the static round trip: 44 of 100 measured; with the pace,
    none (the test above)."""
    reasons = end_reasons("l2_static_reconfiguration", "random", governor_reel_in_pace=None)
    assert reasons["slack_tether"] >= 20, reasons


def test_reel_in_pace_is_the_static_tension():
    """From rest at the static equilibrium, a full reel-in command speeds the reel up by the
    pace x the tension-safe acceleration x dt: the static tension per unit mass 9 n^2 l
    (U_xx = 9 at L2, docs/physics.md) x 0.5 d at 10 km, 1.54e-4 m/s, x 0.5 in the task."""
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
    assert rate() == pytest.approx([0.5 * expected] * 2, rel=0.02)  # the task's 0.5
    assert rate(governor_reel_in_pace=1.0) == pytest.approx([expected] * 2, rel=0.02)
    assert rate(governor_reel_in_pace=2.0) == pytest.approx([2 * expected] * 2, rel=0.02)
    # off: the hardware's 1e-6 m/s^2, held back only by the braking curve toward the floor
    # (at the floor's tension, 1.8e-3 m/s here)
    assert np.all(rate(governor_reel_in_pace=None) < 5 * expected)


def test_pace_braking_curve_is_the_path_mean():
    """From rest at 20 km, a full reel-in command, with the pace out of the way (1000): the
    reel reaches the braking curve toward the 1 km floor, s = b (sqrt(2.25 dt^2 + 2 d/b) -
    1.5 dt) (stop within the distance d left, one interval late), with b = half the static
    tension 9 n^2 l per unit mass times (1 + l_min/l)/2, the mean over the path; without the
    pace, times l_min/l, its value at the floor: 8.3 against 2.6 mm/s."""
    from tether_gym.envs.formation_env import TetherFormationEnv
    from tether_gym.physics import units

    def rate(**kw):
        env = TetherFormationEnv(scenario="l2_static_reconfiguration", theta_noise_deg=0.0,
                                 phi_noise_deg=0.0, phi_deg=[90.0, 90.0],
                                 theta_deg=[0.0, 180.0], tether_length_m=20_000.0,
                                 length_schedule=[[0.0, 20_000.0]], **kw)
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([-1.0, -1.0, 0.0, 0.0, 0.0], np.float32))
        return info["tether_rate_m_s"]

    dt = 0.5 * 86400.0
    length, floor = 20_000.0, 1_000.0
    tension = 9.0 * units.N_RAD_S**2 * length  # per unit mass [m/s^2]

    def curve(scale):
        b = 0.5 * tension * scale
        return b * (np.sqrt(2.25 * dt * dt + 2.0 * (length - floor) / b) - 1.5 * dt)

    path, at_floor = curve(0.5 * (1.0 + floor / length)), curve(floor / length)
    assert path == pytest.approx(8.3e-3, rel=0.01) and at_floor == pytest.approx(2.6e-3, rel=0.02)
    assert rate(governor_reel_in_pace=1000.0) == pytest.approx([-path] * 2, rel=0.02)
    assert rate(governor_reel_in_pace=None) == pytest.approx([-at_floor] * 2, rel=0.02)


def _held_saturated_slack(scenario: str, hold: int, seed: int, **overrides) -> int:
    """Episodes of 64 that end slack under +-1 reels held ``hold`` steps (a saturated policy)."""
    b = 64
    venv = TetherFormationVectorEnv(b, scenario=scenario,
                                    autoreset_mode=AutoresetMode.DISABLED, **overrides)
    rng = np.random.default_rng(seed)
    venv.reset(seed=seed)
    n = venv.n_tethers
    a = np.zeros((b, n + 3))
    done = np.zeros(b, dtype=bool)
    slack = np.zeros(b, dtype=bool)
    k = 0
    while not done.all():
        if k % hold == 0:
            a[:, :n] = rng.choice([-1.0, 1.0], (b, n))
        _, _, term, trunc, info = venv.step(a)
        slack |= ~done & (np.asarray(info["termination_reason"]) == "slack_tether")
        done |= term | trunc
        k += 1
    return int(slack.sum())


@pytest.mark.parametrize("seed", [200, pytest.param(300, marks=pytest.mark.slow)])
def test_the_spacing_damper_keeps_held_saturated_reels_taut(seed):
    """HaloStationkeeping-v2: saturated reels held 5 steps desynchronise the pair (one tether
    spins up while the other counter-rotates, the spacing error swings past 100 deg) until a
    tether slackens; the shield's spacing damper (``governor_spacing_gain``, 4 on this task)
    keeps every episode taut.  Seeds not used to choose the gain."""
    assert _held_saturated_slack("halo_stationkeeping_v2", 5, seed,
                                 governor_spacing_gain=0.0) >= 1
    assert _held_saturated_slack("halo_stationkeeping_v2", 5, seed) == 0


def _held_pair_lengths(**overrides) -> np.ndarray:
    venv = TetherFormationVectorEnv(8, scenario="halo_stationkeeping_v2",
                                    autoreset_mode=AutoresetMode.DISABLED, **overrides)
    venv.reset(seed=3)
    a = np.zeros((8, 5))
    a[:, :2] = 0.6
    for _ in range(150):
        _, _, term, _, info = venv.step(a)
        assert not term.any()
    return np.asarray(info["tether_length_m"])


def test_the_spacing_damper_moves_the_pair_apart_about_the_mean_target():
    """The damper shifts the two targets of the pair by opposite amounts: a held action's mean
    length still ends at the target, 200 x (1 + 0.25 x 0.6) = 230 m, within 5 cm, each tether
    within 0.5 m of it, and the two apart (without the damper they end together)."""
    lengths = _held_pair_lengths()
    np.testing.assert_allclose(lengths.mean(axis=1), 230.0, atol=0.05)
    np.testing.assert_allclose(lengths, 230.0, atol=0.5)
    assert np.ptp(lengths, axis=1).max() > 0.05
    assert np.ptp(_held_pair_lengths(governor_spacing_gain=0.0), axis=1).max() < 0.01


def test_a_spacing_gain_where_it_cannot_act_is_refused():
    """``governor_spacing_gain`` acts on a pair's reel targets: with the spin pump (its own
    damper), with rate commands (no targets) or without a pair it is refused by name."""
    from tether_gym.envs import ConfigError, load_scenario

    for ov, why in ((dict(spin_pump=True), "own damper"), (dict(reel_command="rate"), "rate")):
        with pytest.raises(ConfigError, match=rf"governor_spacing_gain = 4.0 .*{why}"):
            load_scenario("halo_stationkeeping_v2", **ov)
    assert load_scenario("halo_stationkeeping_v2", reel_governor=False).actuators \
        .governor_spacing_gain == 4.0  # the shield off: kept, and off with the governor
