"""The actuator options ``reel_command: target`` and ``schedule``, and ``thrust_frame:
tether_line``.

Exploration must not steer the formation by itself.  With rate commands a reel-in follows a
command within one interval and a payout at the tension's pace, so zero-mean reel noise
ratchets the tethers inward; a force across a collinear pair turns its tethers oppositely.
The options put the cure in the env: a reel action asks for a *length* (the reel stops there;
with ``schedule`` a length relative to the task's schedule), and only the part of the thrust
along the tether line is fired.

Zero-mean here is exact: the episodes come in antithetic pairs (actions a and -a, held for
the same steps), so any change of the mean length is the actuator's asymmetry, not sampling.
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_gym.envs import ConfigError, load_scenario
from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.physics import units

B = 16  # 8 antithetic pairs
HOLDS = (1, 2, 5, 20, 100)


def _venv(scenario: str, **ov) -> TetherFormationVectorEnv:
    return TetherFormationVectorEnv(B, scenario=scenario, autoreset_mode=AutoresetMode.DISABLED,
                                    **ov)


def _mean_length(scenario: str, days: int, hold: int | None, seed: int = 0,
                 draw: str = "uniform", **ov):
    """Mean tether length [m] after ``days`` under antithetic reel actions, zero thrust; and
    how many episodes terminated.  ``draw``: ``uniform`` in [-1, 1] or ``bang`` (+-1, a
    saturated policy), redrawn every ``hold`` steps (None: action 0); or ``ou``, an
    Ornstein-Uhlenbeck process of time constant ``hold`` steps and std 0.6, clipped."""
    env = _venv(scenario, **ov)
    env.reset(seed=seed)
    n = env.config.n_tethers
    rng = np.random.default_rng(seed + 1000 * (hold or 0))
    a = np.zeros((B, n + 3), np.float32)
    x = np.zeros((B // 2, n))
    ended = np.zeros(B, dtype=bool)
    for k in range(days):
        half = None
        if draw == "ou":
            x += -x / hold + np.sqrt(2.0 / hold) * 0.6 * rng.normal(size=x.shape)
            half = np.clip(x, -1.0, 1.0)
        elif hold and k % hold == 0:
            half = (rng.uniform(-1.0, 1.0, (B // 2, n)) if draw == "uniform"
                    else rng.choice([-1.0, 1.0], (B // 2, n)))
        if half is not None:
            a[:, :n] = np.concatenate([half, -half])
        _, _, term, trunc, _ = env.step(a)
        ended |= term
        if np.all(ended | trunc):
            break
    return float(units.nd_to_m(env._batch.l.mean())), int(ended.sum())


def _length_range_m(cfg) -> float:
    """The task's length range [m]: the schedule's longest minus its shortest length; for a
    constant schedule, the lengths actions -1 and +1 ask for about it (``reel_command:
    schedule``) or the target range (``target``)."""
    lengths = np.array([ls for _, ls in cfg.task.length_schedule], dtype=float)
    if np.ptp(lengths) > 0.0:
        return float(np.ptp(lengths))
    act = cfg.actuators
    if act.reel_command == "schedule":
        return float(np.ptp(act.target_of_action(np.array([-1.0, 1.0]), lengths.max())))
    lo, hi = act.target_range
    return hi - lo


def _drift_percent(scenario, days, hold, draw="uniform", **ov) -> tuple[float, int]:
    cfg = load_scenario(scenario, **ov)
    base, _ = _mean_length(scenario, days, None, **ov)
    mean, ended = _mean_length(scenario, days, hold, draw=draw, **ov)
    return 100.0 * (mean - base) / _length_range_m(cfg), ended


def _held_lengths(scenario: str, action: float, steps: int, seed: int = 3, **ov) -> np.ndarray:
    """Tether lengths [m] (steps, B, N) under one reel action held on every tether, zero
    thrust; no episode may terminate."""
    env = _venv(scenario, **ov)
    env.reset(seed=seed)
    a = np.zeros((B, env.config.n_tethers + 3), np.float32)
    a[:, :env.config.n_tethers] = action
    lengths = []
    for _ in range(steps):
        _, _, term, _, info = env.step(a)
        assert not term.any()
        lengths.append(info["tether_length_m"])
    return np.array(lengths)


def test_defaults_are_the_v1_commands():
    a = load_scenario("halo_retrieval").actuators
    assert (a.reel_command, a.thrust_frame, a.reel_target_range_m) == ("rate", "rotating", None)


def test_bad_settings_name_the_field_and_the_range():
    with pytest.raises(ConfigError, match=r"actuators.reel_target_range_m = \[10.0, 700.0\] "
                       r"is out of range: allowed lo < hi within \[45, 600\] m"):
        load_scenario("halo_retrieval", reel_target_range_m=[10.0, 700.0])
    with pytest.raises(ConfigError, match="reel_command"):
        load_scenario("halo_retrieval", reel_command="length")
    with pytest.raises(ConfigError, match=r"thrust_frame = 'tether_line' needs a pair of "
                       r"tethers \(N = 2\), this formation has N = 3"):
        load_scenario("formation", sub_masses_kg=[50.0, 50.0, 50.0], thrust_frame="tether_line")


@pytest.mark.parametrize("action, expected_m", [(0.5, 225.0), (-0.6, 170.0)])
def test_a_target_is_approached_and_is_a_stop(action, expected_m):
    """HaloStationkeeping (range 150-250 m): a held action a asks for 150 + (a + 1)/2 x 100 m;
    the reel closes the gap with the 15-day time constant and never passes the target."""
    lengths = _held_lengths("halo_stationkeeping", action, 150, reel_command="target")
    np.testing.assert_allclose(lengths[-1], expected_m, atol=0.05)
    start = 200.0
    assert np.all((lengths - expected_m) * np.sign(start - expected_m) >= -1e-3)  # no overshoot
    # about a 15-day first-order approach: ~63 % of the way after 15 days, beyond the ramp
    frac = (start - lengths[14].mean()) / (start - expected_m)
    assert 0.45 < frac < 0.75, frac


@pytest.mark.parametrize("action", [0.6, -0.4])
def test_a_schedule_target_is_relative_to_the_schedule(action):
    """HaloStationkeeping-v2 (``reel_command: schedule``, span 1.25 about the constant
    200 m): a held action a asks for 200 x (1 + 0.25 a) m, the map of
    ``ActuatorConfig.target_of_action``; reached with the 15-day approach, no overshoot."""
    cfg = load_scenario("halo_stationkeeping_v2")
    expected_m = 200.0 * (1.0 + 0.25 * action)
    assert cfg.actuators.target_of_action(action, 200.0) == pytest.approx(expected_m)
    # the map alone, without the shield's spacing damper (test_governor.py), which moves the
    # pair's two targets apart about this mean
    lengths = _held_lengths("halo_stationkeeping_v2", action, 150, governor_spacing_gain=0.0)
    np.testing.assert_allclose(lengths[-1], expected_m, atol=0.05)
    assert np.all((lengths - expected_m) * np.sign(200.0 - expected_m) >= -1e-3)


def test_a_log_schedule_target_follows_the_schedule():
    """``reel_target_scale: log``: action a asks for the scheduled length x span^a; on the
    station-keeping's constant 200 m with span 1.5, held a = 0.5 ends at 200 x 1.5^0.5 =
    244.9 m and a = -0.5 at 200 / 1.5^0.5 = 163.3 m.  The deployment's map is the same with
    span 2 (its 500 m end x 2^0.3 = 615.6 m is clipped to its 600 m limit; 500 / 2^0.5 =
    353.6 m)."""
    dep = load_scenario("halo_deployment_v2")
    assert dep.actuators.target_of_action([0.3, -0.5], 500.0) == pytest.approx(
        [600.0, 500.0 / 2.0 ** 0.5])
    ov = dict(reel_target_scale="log", reel_target_span=1.5, governor_spacing_gain=0.0)
    for action in (0.5, -0.5):
        expected_m = 200.0 * 1.5 ** action
        lengths = _held_lengths("halo_stationkeeping_v2", action, 200, seed=5, **ov)
        np.testing.assert_allclose(lengths[-1], expected_m, atol=0.05)


def test_the_rate_to_action_map_inverts_the_target_maps():
    """``core.reel_actions``: the action that asks for l + rate x T is the rate the servo
    runs at, in every reel command (the controller and the paper's laws act through it)."""
    from tether_gym.envs import core

    t = np.array([10.0])
    for name in ("halo_stationkeeping_v2", "halo_deployment_v2"):
        cfg = load_scenario(name)
        length = core.scheduled_length_m(cfg, t) * np.array([1.05, 0.95])
        rate = 1e-3 * length / units.SECONDS_PER_DAY * np.array([[1.0, -1.0]])  # 0.1 %/day
        a = core.reel_actions(cfg, rate, length, t)
        assert np.all(np.abs(a) < 1.0), a
        sched = core.scheduled_length_m(cfg, t + cfg.task.control_interval_days)
        target = cfg.actuators.target_of_action(a, sched)
        got = (target - length) / (cfg.actuators.reel_target_time_days * units.SECONDS_PER_DAY)
        np.testing.assert_allclose(got, rate, rtol=1e-9)
    cfg = load_scenario("halo_stationkeeping_v2", reel_command="target",
                        reel_target_range_m=[150.0, 250.0])
    rate, length = np.array([[3e-5, -2e-5]]), np.array([[210.0, 190.0]])
    a = core.reel_actions(cfg, rate, length, t)
    got = (cfg.actuators.target_of_action(a) - length) / (15.0 * units.SECONDS_PER_DAY)
    np.testing.assert_allclose(got, rate, rtol=1e-9)


@pytest.mark.parametrize("hold", HOLDS)
def test_held_zero_mean_targets_do_not_ratchet_the_stationkeeping(hold):
    """HaloStationkeeping-v2 (span 1.25 about 200 m, a reel-in pace of 0.4), 120 days:
    measured +0.2 to +2.5 % of its 100 m range; rate commands lose 48 % at hold 1 (below)."""
    drift, ended = _drift_percent("halo_stationkeeping_v2", 120, hold)
    assert abs(drift) <= 4.0 and ended == 0, (drift, ended)


@pytest.mark.parametrize("scenario, days", [("halo_stationkeeping_v2", 120),
                                             ("halo_retrieval_v2", 200),
                                             ("l2_static_reconfiguration_v2", 200)])
@pytest.mark.parametrize("tau", [3, 30])
def test_correlated_exploration_does_not_drift_the_targets(scenario, days, tau):
    """Ornstein-Uhlenbeck reel actions (time constants 3 and 30 steps, std 0.6): measured
    within 1.7 % of the range on the station-keeping and the retrieval, +1.8 and +3.9 % on
    the static round trip."""
    drift, ended = _drift_percent(scenario, days, tau, draw="ou")
    assert abs(drift) <= 4.0 and ended == 0, (drift, ended)


@pytest.mark.parametrize("scenario, days", [("halo_retrieval_v2", 200),
                                             ("l2_static_reconfiguration_v2", 200)])
@pytest.mark.parametrize("hold", [1, 5, 50])
def test_saturated_exploration_does_not_drift_the_targets(scenario, days, hold):
    """Saturated reel actions (+-1, a saturated policy) redrawn every 1, 5 or 50 steps:
    measured within 0.7 % of the retrieval's range, -4.0 to +2.3 % of the static round
    trip's."""
    drift, ended = _drift_percent(scenario, days, hold, draw="bang")
    assert abs(drift) <= 5.0 and ended == 0, (drift, ended)


def test_saturated_exploration_does_not_drift_the_stationkeeping():
    """HaloStationkeeping-v2, saturated reel actions (+-1, 150 or 250 m) redrawn every 1, 5 or
    50 steps, 120 days: measured +1.6, +0.3 and +1.0 % of the 100 m range.  Each flip asks
    for the rate limit both ways, and the reel brakes a payout at the hardware's inward limit
    but a reel-in only at the tension's outward one: the reel-in pace of 0.4 (a reel-in
    speeds up at 0.4 x the tension's pace) balances the two (measured at hold 1: -8.3 % at
    0.5, +18.3 % at 0.3)."""
    for hold in (1, 5, 50):
        drift, ended = _drift_percent("halo_stationkeeping_v2", 120, hold, draw="bang")
        assert abs(drift) <= 4.0 and ended == 0, (hold, drift, ended)


def test_rate_commands_ratchet_where_targets_do_not():
    drift, _ = _drift_percent("halo_stationkeeping", 120, 1)
    assert drift < -30.0, drift  # measured -47.7 % of the range


@pytest.mark.parametrize("hold", HOLDS)
def test_held_zero_mean_targets_do_not_ratchet_the_retrieval(hold):
    """HaloRetrieval-v2 (span 1.25 about the schedule), 200 days: measured within 0.05 % of
    its 450 m range at every hold."""
    drift, ended = _drift_percent("halo_retrieval_v2", 200, hold)
    assert abs(drift) <= 4.0 and ended == 0, (drift, ended)


@pytest.mark.parametrize("hold", HOLDS)
def test_held_zero_mean_targets_do_not_ratchet_the_static_round_trip(hold):
    """L2StaticReconfiguration-v2 (span 1.5 about the schedule, a 13.5-day servo, a
    reel-in pace of 1.25), 200 days: measured -0.3 to +3.6 % of its 40 km range (+5.6 % at
    hold 1 with a pace of 1; with the v2 targets over the 1-60 km limits, -22.7 %)."""
    drift, ended = _drift_percent("l2_static_reconfiguration_v2", 200, hold)
    assert abs(drift) <= 4.0 and ended == 0, (drift, ended)


def test_the_static_turnaround_is_won_with_a_margin():
    """L2StaticReconfiguration-v2's first leg asks for 40 km in 52 days.  Each held action (on
    both reels until the turnaround, then 0) from 0.6 to 1 makes the 50 km turnaround and wins
    the episode, and near the bound the lengths reach the middle of its 1 km tolerance
    (measured on seeds 10000-10004: -10.0, -1.6, -0.7, +0.2 and +0.2 km at 0, 0.5, 0.6, 0.8
    and 1).  With the 15-day servo no held action came closer than -0.7 km (0.75 to 1: -0.96
    to -0.67 km), so a winning policy had to pay out at nearly the reel's limit all the way,
    within 0.3 km of failing, and the PPO recipe's final models won 75-99 %."""
    held = np.array([0.0, 0.5, 0.6, 0.8, 1.0])
    env = TetherFormationVectorEnv(len(held), scenario="l2_static_reconfiguration_v2",
                                   autoreset_mode=AutoresetMode.DISABLED)
    env.reset(seed=10_000)
    n = env.config.n_tethers
    t_turn, l_turn = max(env.config.task.length_schedule, key=lambda w: max(w[1]))
    assert max(l_turn) == 50_000.0  # the task's turnaround (Eq. 26), at day 51.79
    a = np.zeros((len(held), n + 3), np.float32)
    turnaround = None
    for _ in range(env.horizon_steps):
        a[:, :n] = held[:, None] if turnaround is None else 0.0
        _, _, term, trunc, info = env.step(a)
        assert not term.any()
        if turnaround is None and info["time_days"][0] >= t_turn:
            turnaround = info["tether_length_m"].mean(axis=1) - max(l_turn)
        if trunc.all():
            break
    assert trunc.all()
    np.testing.assert_array_equal(info["is_success"], [False, False, True, True, True])
    assert turnaround[0] < -9_000.0 and -2_000.0 < turnaround[1] < -1_000.0, turnaround
    assert np.all(np.abs(turnaround[2:]) < 1_000.0), turnaround
    assert np.all(np.abs(turnaround[3:]) < 500.0), turnaround


@pytest.mark.xfail(strict=True, reason="HaloDeployment-v2 (the env's spin pump, span 2 "
                   "about the schedule, log): zero-mean targets held 1-100 steps end 17-46 % "
                   "of its 450 m range short of action 0's length and slacken 0-2 of 16 "
                   "episodes (measured; Ornstein-Uhlenbeck at 3 and 30 steps -35 and -31 %, "
                   "saturated -29 to -46 % and 0-3 slack; span 4 without the pump: -19 to -45 %, "
                   "2-8 slack): "
                   "a payout from 50 m leaves the formation almost without spin (h = l^2 "
                   "(theta' + 1) is kept: 30 n at 50 m is 0.0 n at 305 m), where the tidal "
                   "tension across the Sun line is negative and the pumping stops; the pump "
                   "then allows no outward reel acceleration and the governor reels in to "
                   "keep the tethers taut")
def test_held_zero_mean_targets_keep_the_deployment_taut():
    drift, ended = _drift_percent("halo_deployment_v2", 460, 20)
    assert ended == 0 and abs(drift) <= 5.0, (drift, ended)


def _random_thrust(frame: str, hold: int) -> dict:
    env = _venv("halo_stationkeeping", thrust_frame=frame)
    env.reset(seed=1)
    rng = np.random.default_rng(hold)
    a = np.zeros((B, 5), np.float32)
    ended = np.zeros(B, dtype=bool)
    worst = np.zeros(B)
    slack = np.zeros(B, dtype=bool)
    for k in range(360):
        if k % hold == 0:
            a[:, 2:] = rng.uniform(-1.0, 1.0, (B, 3))
        _, _, term, trunc, info = env.step(a)
        live = ~ended
        worst[live] = np.maximum(worst[live], info["max_spacing_error_deg"][live])
        slack |= live & (info["termination_reason"] == "slack_tether")
        ended |= term | trunc
        if ended.all():
            break
    return {"worst_spacing_deg": worst, "slack": int(slack.sum())}


@pytest.mark.parametrize("hold", [1, 20])
def test_random_thrust_along_the_line_does_not_scissor_the_pair(hold):
    """HaloStationkeeping with random thrust (zero reels) until the orbit is lost: measured
    along the line, no slack and a worst spacing error of 7-10 deg; in the rotating frame
    8-16 of 16 episodes slack and the spacing goes to 117-178 deg."""
    line = _random_thrust("tether_line", hold)
    assert line["slack"] == 0 and line["worst_spacing_deg"].max() < 20.0, line
    rotating = _random_thrust("rotating", hold)
    assert rotating["slack"] >= B // 4, rotating  # the contrast (measured 8 and 16 of 16)


def _line_and_turn(env):
    """The line u_1 - u_2 (B, 3) and half an interval's turn of it, from the state."""
    y = env._batch.y
    line = y[:, 6:9] - y[:, 12:15]
    spin = np.zeros(len(y))
    for o in (6, 12):
        spin += (y[:, o] * y[:, o + 4] - y[:, o + 1] * y[:, o + 3]) / (y[:, o] ** 2
                                                                     + y[:, o + 1] ** 2)
    return line, 0.5 * spin / 2 * env._batch.dt


@pytest.mark.parametrize("spin_nmean", [10.0, 30.0])
def test_only_the_force_along_the_aimed_line_is_fired(spin_nmean):
    """A force along the tether line as it is now is fired as its component on the line as it
    will be halfway through the interval: cos of the half-interval turn, a force across it in
    the spin plane sin of it (0.086 rad at 10 n, 0.26 rad at 30 n: the lead is seen)."""
    env = _venv("halo_stationkeeping", thrust_frame="tether_line", spin_nmean=spin_nmean,
                spin_range_nmean=[spin_nmean, spin_nmean])
    env.reset(seed=0)
    line, turn = _line_and_turn(env)
    line /= np.linalg.norm(line, axis=1, keepdims=True)
    across = np.stack([-line[:, 1], line[:, 0], np.zeros(B)], axis=1)
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    a = np.zeros((B, 5), np.float32)
    a[: B // 2, 2:] = line[: B // 2]
    a[B // 2:, 2:] = across[B // 2:]
    _, _, _, _, info = env.step(a)
    fired = info["thrust_newton"] / env.config.actuators.max_thrust_newton
    np.testing.assert_allclose(fired[: B // 2], np.abs(np.cos(turn[: B // 2])), atol=2e-3)
    np.testing.assert_allclose(fired[B // 2:], np.abs(np.sin(turn[B // 2:])), atol=2e-3)
    assert np.all(np.abs(np.sin(turn)) > 0.05)  # a lead of 0 would fire ~0 across the line


def test_a_fast_spin_fires_the_force_as_commanded():
    """Above 1 rad of turn per interval a held force sweeps across the line: fired whole."""
    env = _venv("halo_stationkeeping", thrust_frame="tether_line", spin_nmean=80.0,
                spin_range_nmean=[80.0, 80.0])
    env.reset(seed=0)
    _, turn = _line_and_turn(env)
    assert np.all(2 * np.abs(turn) > 1.0)
    a = np.zeros((B, 5), np.float32)
    a[:, 4] = 1.0  # along z, across the spin plane
    _, _, _, _, info = env.step(a)
    np.testing.assert_allclose(info["thrust_newton"], env.config.actuators.max_thrust_newton,
                               rtol=1e-12)


def _gaussian_exploration(scenario: str, **ov) -> tuple[dict, float]:
    """Termination reasons and mean length of 32 episodes under N(0, 1) actions clipped to
    [-1, 1], redrawn every step (a fresh PPO policy's exploration, log std 0)."""
    env = TetherFormationVectorEnv(32, scenario=scenario, autoreset_mode=AutoresetMode.DISABLED,
                                   **ov)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    ended = np.zeros(32, dtype=bool)
    steps = np.zeros(32)
    for _ in range(env.config.task.horizon_days.__int__()):
        a = np.clip(rng.normal(0.0, 1.0, (32, env.config.n_tethers + 3)), -1, 1)
        _, _, term, trunc, info = env.step(a.astype(np.float32))
        steps[~ended] += 1
        ended |= term | trunc
        if ended.all():
            break
    reasons, counts = np.unique(info["termination_reason"], return_counts=True)
    return dict(zip(reasons.tolist(), counts.tolist(), strict=True)), float(steps.mean())


def test_exploration_without_thrust_keeps_the_retrieval_orbit():
    reasons, steps = _gaussian_exploration("halo_retrieval_v2", max_thrust_newton=0.0)
    assert reasons == {"": 32} and steps == 460.0, (reasons, steps)


def test_the_stationkeeping_schedule_map_is_its_former_target_range():
    """HaloStationkeeping-v2's reel map (span 1.25 about its constant 200 m) asks for what its
    first v2 design asked for (targets over 150-250 m): the same episode under random
    actions, within float rounding (the two maps round differently).  The map alone: both
    without the spacing damper, which that design did not have either."""
    rng = np.random.default_rng(7)
    actions = rng.uniform(-1.0, 1.0, (60, B, 5)).astype(np.float32)
    lengths = []
    for ov in (dict(governor_spacing_gain=0.0),
               dict(reel_command="target", reel_target_range_m=[150.0, 250.0],
                    governor_spacing_gain=0.0)):
        env = _venv("halo_stationkeeping_v2", **ov)
        env.reset(seed=11)
        for a in actions:
            _, _, term, _, info = env.step(a)
            assert not term.any()
        lengths.append(info["tether_length_m"])
    np.testing.assert_allclose(lengths[0], lengths[1], rtol=1e-6)


@pytest.mark.slow
def test_the_payout_pace_admits_a_noisy_static_policy():
    """L2StaticReconfiguration-v2's first leg runs at the tension's outward limit (2e-9 m/s^2
    at 10 km: ~50 days to full speed), so each dip of a noisy payout command loses speed the
    reel takes days to regain; with ``governor_payout_pace: 1`` (an option the task does not
    set) a payout toward a target ahead slows only at the pace it speeds up.  The controller
    with action noise of std 0.3 on 64 episodes (seeds 20000-20063): measured 50 % with the
    pace, 0 % without; the noiseless controller 100 % both ways (with the 15-day servo: 42 %,
    0 %, 100 and 98 %).  (A 10-day servo at span 1.3 instead won 31 % of 16 at the price of
    +7.1 % drift: docs/environments.md, "Actions that exploration cannot steer".)"""
    from tether_gym.agents.runner import evaluate

    noisy = "classical:noise=0.3"
    paced = evaluate(["classical", noisy], "l2_static_reconfiguration_v2", n_episodes=64,
                     seed=20_000, governor_payout_pace=1.0).policies
    unpaced = evaluate([noisy], "l2_static_reconfiguration_v2", n_episodes=64,
                       seed=20_000).policies
    assert paced["classical"].success_rate >= 0.95
    assert unpaced[noisy].success_rate <= 0.05 < 0.25 <= paced[noisy].success_rate, (
        unpaced[noisy].success_rate, paced[noisy].success_rate)


def _rates_after_a_dip(pace):
    """L2StaticReconfiguration-v2, one formation: action +1 for 60 steps, then one step of
    action 0 (the target still ahead), then +1 again; the mean reel rate [m/s] per step."""
    env = _venv("l2_static_reconfiguration_v2", governor_payout_pace=pace)
    env.reset(seed=2)
    a = np.zeros((B, 5), np.float32)
    rates = []
    for k in range(64):
        a[:, :2] = 0.0 if k == 60 else 1.0
        _, _, term, _, info = env.step(a)
        assert not term.any()
        rates.append(info["tether_rate_m_s"].mean())
    return np.array(rates)


def test_a_payout_dip_costs_the_paced_reel_little_speed():
    """With the payout pace a one-step dip of the command slows the payout by at most the
    tension-safe acceleration over the interval (the pace it regains speed at); without it
    the reel brakes at the hardware's 1e-6 m/s^2 and needs days to recover."""
    paced, unpaced = _rates_after_a_dip(1.0), _rates_after_a_dip(None)
    np.testing.assert_allclose(paced[:60], unpaced[:60], rtol=1e-9)  # the same until the dip
    lost_paced = paced[59] - paced[60:].min()
    lost_unpaced = unpaced[59] - unpaced[60:].min()
    assert lost_paced < 0.2 * lost_unpaced, (lost_paced, lost_unpaced)


def test_the_payout_pace_keeps_the_spread_limit():
    """HaloStationkeeping-v2 (``governor_max_length_ratio`` 1.5) with the payout pace on and
    the pair asked apart and back (+1/-1, then -1/+1) every 40 steps, the widest targets
    (250 m against 150 m, 1.67x): the spread limit still stops the payout, so the longer
    tether stays within 1.5x the shorter (plus one interval's travel)."""
    env = _venv("halo_stationkeeping_v2", governor_payout_pace=1.0)
    env.reset(seed=6)
    a = np.zeros((B, 5), np.float32)
    worst = 0.0
    for k in range(200):
        a[:, 0], a[:, 1] = (1.0, -1.0) if (k // 40) % 2 == 0 else (-1.0, 1.0)
        _, _, term, _, info = env.step(a)
        lengths = info["tether_length_m"][~term]
        worst = max(worst, float((lengths.max(axis=1) / lengths.min(axis=1)).max()))
    assert worst <= 1.52, worst
