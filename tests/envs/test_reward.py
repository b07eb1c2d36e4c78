"""The v1 reward recomputed from its documented formula (the env docstring's "Rewards" and
``RewardConfig``), from the SI quantities in ``info``, not from the kernel's own terms."""

from __future__ import annotations

import numpy as np
import pytest

from tether_gym.agents.classical import ClassicalController
from tether_gym.envs import core
from tether_gym.envs.formation_env import TetherFormationEnv
from tether_gym.physics import units


def documented_scales(cfg) -> tuple[np.ndarray, float]:
    """The reward's scales from their documented definitions (the env docstring), from the
    scenario config alone: L_i, tether i's largest leg between waypoints (at least a tenth of
    its longest waypoint) [m]; and the tension scale per unit mass, the nominal tension of a
    tether along x, l_ref ((spin_hi + 1)^2 + 8) n^2 (U_xx = 9), at the longest length l_ref and
    the largest spin spin_hi of the scenario [m/s^2]."""
    f, task, rz = cfg.formation, cfg.task, cfg.randomization
    wl = np.array([lengths for _, lengths in task.length_schedule], dtype=float)  # (K, N) m
    wl = np.broadcast_to(wl.reshape(len(wl), -1), (len(wl), cfg.n_tethers))
    jumps = np.abs(np.diff(wl, axis=0)).max(axis=0) if len(wl) > 1 else np.zeros(cfg.n_tethers)
    leg_m = np.maximum(jumps, 0.1 * wl.max(axis=0))
    spins = [abs(f.spin_nmean), task.target_spin_nmean]
    if rz.spin_range_nmean is not None:
        spins += [abs(v) for v in rz.spin_range_nmean]
    spin_hi = max(spins)
    l_ref_m = max(float(np.max(f.tether_length_m)), float(wl.max()))
    n = units.N_RAD_S
    return leg_m, l_ref_m * ((spin_hi + 1.0) ** 2 + 8.0) * n * n


def expected_terms(env: TetherFormationEnv, info: dict, terminated: bool, at_end: bool,
                   phi_prev: float) -> tuple[dict, float]:
    """The documented terms of one step, and the potential Phi of its state."""
    cfg = env.config
    rw, task = cfg.reward, cfg.task
    n = cfg.n_tethers
    leg_m, t_ref = documented_scales(cfg)
    length_err = np.abs(info["tether_length_m"] - info["scheduled_length_m"])
    d = info["halo_deviation_km"]
    mode = abs(info["halo_unstable_mode_km"])
    halo_bad = 0.5 * d / (d + rw.halo_scale_km) + 0.5 * mode / (mode + rw.halo_mode_scale_km)

    def badness(e):  # g(e) = min(1, e/L_i)/2 + e/(e + length_scale_m)/2
        return 0.5 * np.minimum(1.0, e / leg_m) + 0.5 * e / (e + rw.length_scale_m)

    length_bad = badness(length_err)
    bad = 0.5 * length_bad.mean() + 0.5 * halo_bad
    if rw.momentum_weight > 0:
        # the share of the angular momentum l_f^2 (s_min + 1) per unit mass the final spin
        # criterion needs that the formation lacks (reeling keeps l^2 (theta' + 1))
        final = np.asarray(task.length_schedule[-1][1], dtype=float)
        h = (info["tether_length_m"] / final) ** 2 * (info["tether_spin_nmean"] + 1.0)
        missing = np.clip(1.0 - h.mean() / (cfg.success.min_final_spin_nmean + 1.0), 0.0, 1.0)
        bad = (bad + rw.momentum_weight * missing) / (1.0 + rw.momentum_weight)
    phi = -rw.potential_budget * bad
    out = dict.fromkeys(core.REWARD_TERMS, 0.0)
    out["potential"] = phi - phi_prev
    if terminated:
        out["termination"] = -rw.termination_penalty
    else:
        weights = (rw.spin_weight, rw.spin_floor_weight, rw.plane_weight, rw.config_weight,
                   rw.halo_weight, rw.length_weight, rw.thrust_weight, rw.reel_power_weight,
                   rw.reel_limit_weight)
        unit = rw.quality_budget / env.horizon_steps
        c = unit / sum(weights)
        spin = info["tether_spin_nmean"]
        shortfall = (np.clip((task.target_spin_nmean - spin.mean()) / task.target_spin_nmean,
                             0.0, 1.0) if task.target_spin_nmean > 0 else 0.0)
        floor = np.clip((2.0 * rw.spin_floor_nmean - spin.min()) / rw.spin_floor_nmean, 0.0, 1.0)
        out["spin"] = -c * (rw.spin_weight * shortfall + rw.spin_floor_weight * floor)
        out["plane"] = -c * rw.plane_weight * np.minimum(
            1.0, (info["phi_deviation_deg"] / rw.plane_scale_deg) ** 2).mean()
        out["config"] = -c * rw.config_weight * np.minimum(
            1.0, (info["spacing_error_deg"] / rw.spacing_scale_deg) ** 2).mean()
        out["halo"] = -c * rw.halo_weight * halo_bad
        out["length"] = -c * rw.length_weight * length_bad.mean()
        # reel power |T_i l_i'| against the observation's tension scale x the maximum rate
        m_i = np.asarray(cfg.formation.sub_masses_kg)
        reel = np.minimum(1.0, np.abs(info["tension_newton"] / m_i * info["tether_rate_m_s"])
                          / (t_ref * cfg.actuators.max_reel_rate_m_s))
        thrust_frac = info["thrust_newton"] / cfg.actuators.max_thrust_newton
        if cfg.actuators.thrust_command == "hold":
            # the effort prices the action's own thrust, thrust_residual_share of it, not
            # the env's station-keeping loop
            assert cfg.actuators.thrust_residual_share == 0.0
            thrust_frac = 0.0
        out["effort"] = -c * (rw.thrust_weight * thrust_frac + rw.reel_power_weight * reel.mean())
        out["alive"] = unit
        # intermediate waypoints, on the first control step at or after each
        wps = task.length_schedule
        inner = wps[1:-1]
        t, dt = info["time_days"], task.control_interval_days
        for tk, lk in inner:
            if rw.waypoint_budget > 0 and t - dt < tk <= t:
                err = np.abs(info["tether_length_m"] - np.asarray(lk))
                out["final"] += rw.waypoint_budget / len(inner) * (1.0 - badness(err).mean())
        if at_end:
            final = np.asarray(task.length_schedule[-1][1])
            err = np.abs(info["tether_length_m"] - final)
            out["final"] += rw.final_length_budget * (1.0 - badness(err).mean())
    if (terminated or at_end) and info["is_success"]:
        out["success"] = rw.success_bonus
    assert n == len(info["tether_length_m"])
    return out, phi


def fly(env, policy, seed):
    obs, info = env.reset(seed=seed)
    _, phi = expected_terms(env, info, False, False, 0.0)
    phi0, ret, steps = phi, 0.0, 0
    while True:
        action = policy(obs)
        obs, r, term, trunc, info = env.step(action)
        steps += 1
        want, phi = expected_terms(env, info, term, trunc, phi)
        for t in core.REWARD_TERMS:
            assert info[f"reward_{t}"] == pytest.approx(want[t], rel=1e-6, abs=1e-12), \
                (steps, t, info[f"reward_{t}"], want[t])
        ret += r
        if term or trunc:
            return ret, phi0, phi, info


def test_terms_follow_their_formulas_and_the_success_bonus_is_paid():
    """Station-keeping for 60 days under the classical controller: every term is its
    formula, the potential telescopes, and the successful last step pays the bonus."""
    env = TetherFormationEnv("halo_stationkeeping", horizon_days=60.0)
    ctl = ClassicalController(env.config)
    ret, phi0, phi_end, info = fly(env, lambda o: ctl.predict(o)[0], seed=3)
    assert info["is_success"] and info["reward_success"] == 10.0
    # return = quality (<= budget) + (Phi_T - Phi_0) + final + bonus
    rw = env.config.reward
    assert 10.0 + (phi_end - phi0) <= ret <= 10.0 + rw.quality_budget + (phi_end - phi0) \
        + rw.final_length_budget + 1e-12


def test_the_momentum_potential_follows_its_formula():
    """HaloDeployment v2 (``reward.momentum_weight`` 2): 60 days of the classical
    controller, every term by its formula; at the reset the formation (50 m, about 30 n)
    holds (50/500)^2 x 31 / 2 = 16 % of the angular momentum 500 m at 1 n needs, so the
    potential starts near -(2 x 0.84)/3 of its budget."""
    env = TetherFormationEnv("halo_deployment_v2", horizon_days=60.0)
    assert env.config.reward.momentum_weight == 2.0
    ctl = ClassicalController(env.config)
    _, phi0, _, _ = fly(env, lambda o: ctl.predict(o)[0], seed=4)
    budget = env.config.reward.potential_budget
    assert -phi0 / budget == pytest.approx(2.0 * (1.0 - 0.01 * 31.0 / 2.0) / 3.0, abs=0.02)


def test_waypoint_term_is_paid_once_at_the_waypoint():
    """A training setting (0 in every task): with waypoint_budget 1 the static round trip
    pays, on the step at or after 51.79 d (day 52.0) and on no other, 1 - g(|l - 50 km|),
    g(e) = min(1, e/40 km)/2 + e/(e + 200 m)/2; the classical controller passes a few tens
    of metres short, so about 0.9; the rest is unchanged."""
    finals, at_waypoint = {}, {}
    for budget in (0.0, 1.0):
        env = TetherFormationEnv("l2_static_reconfiguration", horizon_days=60.0,
                                 waypoint_budget=budget)
        ctl = ClassicalController(env.config)
        obs, info = env.reset(seed=1)
        per_step = []
        while True:
            obs, r, term, trunc, info = env.step(ctl.predict(obs)[0])
            per_step.append(info["reward_final"])
            if info["time_days"] == 52.0:
                at_waypoint[budget] = info["tether_length_m"].copy()
            if term or trunc:
                break
        finals[budget] = np.array(per_step)
    extra = finals[1.0] - finals[0.0]
    assert np.count_nonzero(extra) == 1 and np.flatnonzero(extra)[0] == 103  # day 52.0
    np.testing.assert_array_equal(at_waypoint[0.0], at_waypoint[1.0])  # same flight
    err = np.abs(at_waypoint[1.0] - 50_000.0)
    g = 0.5 * np.minimum(1.0, err / 40_000.0) + 0.5 * err / (err + 200.0)
    assert extra.sum() == pytest.approx(1.0 - g.mean(), rel=1e-9)
    assert 0.8 < extra.sum() < 1.0
    env = TetherFormationEnv("l2_static_reconfiguration", horizon_days=60.0,
                             waypoint_budget=1.0)
    ctl = ClassicalController(env.config)
    fly(env, lambda o: ctl.predict(o)[0], seed=2)  # every term by its formula
    assert env.config.reward.rank_margin == pytest.approx(1.0 - 0.5 - 0.2 - 0.1 - 1.0 - 0.1)


def test_terms_follow_their_formulas_under_random_actions():
    """Random actions on the deployment (reels and thrust): the effort and the schedule terms
    are exercised, and a failed episode returns at most the shaping's budget."""
    env = TetherFormationEnv("halo_deployment", horizon_days=40.0)
    rng = np.random.default_rng(7)
    ret, *_ , info = fly(env, lambda o: rng.uniform(-1, 1, 5).astype(np.float32), seed=0)
    rw = env.config.reward
    assert not info["is_success"]
    assert ret <= rw.quality_budget + rw.potential_budget + rw.final_length_budget


@pytest.mark.parametrize("scenario", ["halo_retrieval", "halo_deployment", "halo_stationkeeping",
                                      "l2_static_reconfiguration", "formation"])
def test_reward_scales_follow_their_definitions(scenario):
    """The scales the formula test uses, from the documented definitions, are the env's own
    (read here, once, from the observation scales the kernel is given)."""
    env = TetherFormationEnv(scenario)
    leg_m, t_ref = documented_scales(env.config)
    scales = env.unwrapped.observation_scales
    np.testing.assert_allclose(leg_m, units.nd_to_m(np.asarray(scales.lscale)), rtol=1e-12)
    assert t_ref == pytest.approx(scales.tension_ref * units.ACCELERATION_UNIT_M_S2, rel=1e-12)


def test_reel_limit_term_is_the_command_the_floor_removed():
    """``reel_limit_weight`` (a training setting, 0 in the shipped tasks): a tether at rest on
    its length floor, commanded to reel in at full rate, has all of its command removed, so
    the term is its whole weight, w_limit x unit / W; a payout command there is flown and
    costs nothing; with the default weight 0 every term is as documented above."""
    over = dict(tether_length_m=45.0, length_schedule=[[0.0, 45.0], [40.0, 50.0]],
                horizon_days=20.0)
    env = TetherFormationEnv("halo_retrieval", reel_limit_weight=2.0, **over)
    rw = env.config.reward
    assert env.config.actuators.min_tether_length_m == 45.0
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.array([-1.0, -1.0, 0.0, 0.0, 0.0], dtype=np.float32))
    assert np.allclose(info["tether_rate_m_s"], 0.0, atol=1e-15)
    weights = (rw.spin_weight, rw.spin_floor_weight, rw.plane_weight, rw.config_weight,
               rw.halo_weight, rw.length_weight, rw.thrust_weight, rw.reel_power_weight,
               rw.reel_limit_weight)
    unit = rw.quality_budget / env.horizon_steps
    assert info["reward_effort"] == pytest.approx(-unit * 2.0 / sum(weights), rel=1e-12)
    _, _, _, _, info = env.step(np.array([0.5, 0.5, 0.0, 0.0, 0.0], dtype=np.float32))
    assert np.all(info["tether_rate_m_s"] > 0.0)
    # flown: only the reel-power part of the effort is left
    m_i = np.asarray(env.config.formation.sub_masses_kg)
    reel = np.minimum(1.0, np.abs(info["tension_newton"] / m_i * info["tether_rate_m_s"])
                      / (documented_scales(env.config)[1] * env.config.actuators.max_reel_rate_m_s))
    assert info["reward_effort"] == pytest.approx(
        -unit / sum(weights) * rw.reel_power_weight * reel.mean(), rel=1e-9)
    plain = TetherFormationEnv("halo_retrieval", **over)
    plain.reset(seed=1)
    ret, *_ = fly(plain, lambda o: np.array([-1.0, -1.0, 0.0, 0.0, 0.0], np.float32), seed=1)
    assert np.isfinite(ret)


def test_every_shipped_task_ranks_by_success():
    """The return ranks policies by success on every shipped scenario: the bonus's tenth
    exceeds the widest spread the shaping can give two episodes (``rank_margin`` > 0)."""
    from tether_gym.envs import load_scenario
    from tether_gym.registration import scenario_names

    margins = {n: load_scenario(n).rank_margin for n in scenario_names()}
    assert all(m > 0 for m in margins.values()), margins
