"""``actuators.thrust_command: hold``: the env's own station-keeping loop holds the halo.

The halo is unstable (the monodromy's eigenvalue of 1502 over a 178.9-day period: an e-fold
every 24 days, ``tether_gym.physics.halo``), so a parent thrust drawn at random walks the
formation off it, and an agent that explores cannot see a successful episode.  With
``hold`` the env flies the periodic LQR of the classical controller on the formation's
centre of mass each interval, and the action's thrust is only a correction on it
(``thrust_residual_share``; 0 on the v2 tasks).
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_gym.agents.classical import ClassicalController
from tether_gym.envs import core, load_scenario
from tether_gym.envs.vector_env import TetherFormationVectorEnv

B = 16
V2_TASKS = ("halo_retrieval_v2", "halo_stationkeeping_v2", "halo_deployment_v2",
            "l2_static_reconfiguration_v2")


def _venv(scenario: str, n: int = B, **ov) -> TetherFormationVectorEnv:
    return TetherFormationVectorEnv(n, scenario=scenario, autoreset_mode=AutoresetMode.DISABLED,
                                    **ov)


def _run(env, actions, seed: int = 0) -> dict:
    """Run every episode to its end; ``actions(k)`` gives step k's (B, N+3) actions.
    Returns the termination reasons (counts), the largest halo deviation [km] of each
    episode, the success flags and the parent's Delta-v [m/s]."""
    env.reset(seed=seed)
    nb = env.num_envs
    ended = np.zeros(nb, dtype=bool)
    worst = np.zeros(nb)
    last = {}
    for k in range(env.config.task.horizon_days.__int__() + 1):
        _, _, term, trunc, info = env.step(actions(k).astype(np.float32))
        live = ~ended
        worst[live] = np.maximum(worst[live], info["halo_deviation_km"][live])
        for key in ("termination_reason", "is_success", "delta_v_m_s"):
            last.setdefault(key, np.empty(nb, dtype=np.asarray(info[key]).dtype))
            last[key][live] = np.asarray(info[key])[live]
        ended |= term | trunc
        if ended.all():
            break
    reasons, counts = np.unique(last["termination_reason"], return_counts=True)
    return {"reasons": dict(zip(reasons.tolist(), counts.tolist(), strict=True)),
            "worst_km": worst, "success": last["is_success"], "dv": last["delta_v_m_s"]}


def _gaussian(shape, hold: int, seed: int = 0):
    """N(0, 1) actions clipped to [-1, 1] (a fresh PPO policy, log std 0), each draw held
    for ``hold`` steps."""
    rng = np.random.default_rng(seed)
    cur = {}

    def actions(k):
        if k % hold == 0:
            cur["a"] = np.clip(rng.normal(0.0, 1.0, shape), -1.0, 1.0)
        return cur["a"]

    return actions


def test_the_env_flies_the_controllers_gains():
    """The loop's gains are the classical controller's (1 km, 0.1 mm/s, half the maximum
    acceleration), and a scenario without ``hold`` carries none."""
    cfg = load_scenario("halo_stationkeeping_v2")
    np.testing.assert_array_equal(core.env_params(cfg).task.hold_gains,
                                  ClassicalController(cfg).gains)
    assert not np.any(core.env_params(load_scenario("halo_stationkeeping")).task.hold_gains)


def test_the_held_halo_keeps_the_stationkeeping_injection_errors():
    """HaloStationkeeping's injection errors (1 km, 0.1 mm/s per axis) with the zero action:
    left alone the unstable mode takes the parent beyond the 10,000 km limit on every
    episode (at ~260 of 360 steps, measured); the env's loop keeps it within the 1,000 km of
    the success criterion on every one (a median of 0.5 km and a largest of 29 km over seeds
    0-15, measured: where the loop saturates, as the classical controller's does)."""
    zero = lambda k: np.zeros((B, 5))  # noqa: E731
    free = _run(_venv("halo_stationkeeping_v2", thrust_command="direct"), zero)
    assert free["reasons"] == {"halo_deviation": B}, free["reasons"]
    held = _run(_venv("halo_stationkeeping_v2"), zero)
    assert held["reasons"] == {"": B}, held["reasons"]
    assert held["worst_km"].max() < load_scenario("halo_stationkeeping_v2").success \
        .halo_tolerance_km, held["worst_km"]
    assert np.median(held["worst_km"]) < 1.0, held["worst_km"]
    assert held["dv"].min() > 0.0  # the loop fires


def test_with_no_residual_the_thrust_action_is_ignored():
    """``thrust_residual_share: 0`` (the v2 tasks): the thrust components change nothing."""
    env = _venv("halo_retrieval_v2", n=2)
    out = []
    for thrust in (0.0, 1.0):
        env.reset(seed=3)
        a = np.zeros((2, 5), np.float32)
        a[:, 2:] = thrust
        for _ in range(20):
            obs, *_ = env.step(a)
        out.append(obs.copy())
    np.testing.assert_array_equal(out[0], out[1])  # one code path, the project's kernel


def test_the_residual_commands_its_share_of_the_thrust():
    """``thrust_residual_share: 0.5`` at a spin above ~58 n (the force fired whole): a held
    +z action adds half of max_thrust_newton along z to the loop's own thrust, measured as
    the fired thrust at the first step from a state on the reference (the loop's part there
    is a few percent of it)."""
    kw = dict(spin_nmean=80.0, spin_range_nmean=[80.0, 80.0], thrust_residual_share=0.5,
              theta_noise_deg=0.0, phi_noise_deg=0.0, theta_rate_noise_nmean=0.0,
              phi_rate_noise_nmean=0.0)
    env = _venv("halo_retrieval_v2", n=2, **kw)
    fired = []
    for z in (0.0, 1.0):
        env.reset(seed=0)
        a = np.zeros((2, 5), np.float32)
        a[:, 4] = z
        _, _, _, _, info = env.step(a)
        fired.append(np.asarray(info["thrust_newton"]))
    fmax = env.config.actuators.max_thrust_newton
    assert np.all(fired[0] < 0.05 * fmax), fired[0]
    np.testing.assert_allclose(fired[1], 0.5 * fmax, rtol=0.1)


@pytest.mark.parametrize("task", ["halo_retrieval_v2", "halo_stationkeeping_v2"])
def test_exploration_keeps_the_halo(task):
    """A fresh policy's exploration (N(0, 1) actions, redrawn every step) never loses the
    orbit: with thrust fired as drawn it lost the retrieval's on 32 of 32 episodes after 317
    steps on average (measured on the line-thrust v2 before the loop)."""
    env = _venv(task)
    res = _run(env, _gaussian((B, env.config.n_tethers + 3), 1))
    assert res["reasons"].get("halo_deviation", 0) == 0, res["reasons"]
    assert res["worst_km"].max() < env.config.success.halo_tolerance_km, res["worst_km"]


@pytest.mark.slow
@pytest.mark.parametrize("hold", [1, 10, 100])
@pytest.mark.parametrize("task", V2_TASKS)
def test_held_exploration_keeps_every_v2_halo(task, hold):
    """The same, on every v2 task, with each draw held 1, 10 or 100 steps (gSDE's, OU's and
    a saturated policy's correlation).  Only the orbit is asserted: slack under held reel
    targets is the tension governor's (tests/envs/test_actions.py).  One exception, the
    loop's authority: on the station-keeping, whose injection errors already saturate it on
    some seeds (29 km on one of 16 with the zero action), draws held 100 steps lose the halo
    on 1 of these 16 episodes (1 of 64 on seeds 1000-1063, none at holds 1, 10 and 30;
    measured); at most 2 are allowed for another machine's rounding."""
    env = _venv(task)
    res = _run(env, _gaussian((B, env.config.n_tethers + 3), hold, seed=hold))
    allowed = 2 if (task == "halo_stationkeeping_v2" and hold == 100) else 0
    assert res["reasons"].get("halo_deviation", 0) <= allowed, res["reasons"]


@pytest.mark.parametrize("task", ["l2_static_reconfiguration_v2", "halo_stationkeeping_v2"])
def test_the_loop_fires_what_the_classical_controller_would(task):
    """Two code paths, one law: the kernel's loop against the controller's numpy LQR (from
    the float32 observation, with thrust_command 'direct'), the fired thrust of 8 episodes
    over 60 steps from the same states.  At L2 (one gain, a line that hardly turns) they
    agree within 5 % (measured 0.97-1.006 from the 1st to the 99th percentile).  On the halo
    the medians agree within 10 % (measured 1.04), single steps by a factor of up to ~4:
    the controller projects its force on the line as it is and then turns it by the lead,
    the kernel projects on the line as it will be halfway through the interval, and the
    LQR's force is mostly across the line, so the small along-line part moves with the
    angle."""
    env = _venv(task, n=8)
    ctl = ClassicalController(load_scenario(task, thrust_command="direct"))
    fmax = env.config.actuators.max_thrust_newton
    obs, _ = env.reset(seed=0)
    ratios = []
    for _ in range(60):
        a = ctl.predict(obs)[0]
        expected = np.linalg.norm(a[:, 2:], axis=1) * fmax
        a[:, 2:] = 0.0  # the env's loop alone
        obs, _, _, _, info = env.step(a)
        fired = np.asarray(info["thrust_newton"])
        m = expected > 1e-3 * fmax
        ratios.extend(fired[m] / expected[m])
    r = np.asarray(ratios)
    assert r.size > 200, r.size
    if task.startswith("l2"):
        assert 0.95 <= np.percentile(r, 1) and np.percentile(r, 99) <= 1.05, \
            np.percentile(r, [1, 99])
    else:
        assert abs(np.median(r) - 1.0) < 0.1, np.median(r)
