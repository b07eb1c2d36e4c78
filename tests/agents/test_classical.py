"""The classical controller: its LQR against the halo's monodromy, and the mission."""

from __future__ import annotations

import numpy as np
import pytest

from tether_gym.agents import classical
from tether_gym.agents.evaluate import evaluate
from tether_gym.envs import core, load_scenario
from tether_gym.physics import halo, stationkeeping


def _key(cfg):
    return core.reference_key(cfg, core.env_params(cfg).reference)


def test_interval_matrices_compose_to_the_monodromy():
    """The product of the per-interval STMs over a period is the orbit's monodromy matrix:
    its largest eigenvalue is the physics core's (1502 for the southern Genesis halo)."""
    cfg = load_scenario("halo_stationkeeping")
    phis, gams, _ = stationkeeping.interval_matrices(_key(cfg), core.FormationBatch(cfg, 1).dt)
    mono = np.eye(6)
    for phi in phis:
        mono = phi @ mono
    orbit = halo.paper_orbit("genesis_south")
    lam = np.max(np.abs(np.linalg.eigvals(mono)))
    assert lam == pytest.approx(abs(orbit.largest_eigenvalue), rel=1e-4)
    assert lam > 1000.0  # the unstable halo (paper: the parent departs after ~4 periods)


def test_periodic_lqr_stabilises_the_halo():
    """Closed loop over one period, prod (Phi_k - Gamma_k K_k): spectral radius < 1."""
    cfg = load_scenario("halo_stationkeeping")
    ctl = classical.ClassicalController(cfg)
    phis, gams, _ = stationkeeping.interval_matrices(_key(cfg), ctl.dt_tau)
    closed = np.eye(6)
    for phi, gam, k in zip(phis, gams, ctl.gains, strict=True):
        closed = (phi - gam @ k) @ closed
    rho = np.max(np.abs(np.linalg.eigvals(closed)))
    assert rho < 0.5


def test_lqr_at_the_l2_point():
    """At L2 the saddle +-sqrt(1 + 2 sqrt 7) = +-2.5083 n (Hill) is stabilised."""
    cfg = load_scenario("l2_static_reconfiguration")
    ctl = classical.ClassicalController(cfg)
    phis, gams, _ = stationkeeping.interval_matrices(_key(cfg), ctl.dt_tau)
    open_rate = np.log(np.max(np.abs(np.linalg.eigvals(phis[0])))) / ctl.dt_tau
    assert open_rate == pytest.approx(np.sqrt(1 + 2 * np.sqrt(7)), rel=1e-6)
    rho = np.max(np.abs(np.linalg.eigvals(phis[0] - gams[0] @ ctl.gains[0])))
    assert rho < 1.0


def test_predict_shapes_and_bounds():
    cfg = load_scenario("halo_deployment")
    ctl = classical.ClassicalController(cfg)
    from tether_gym.envs.vector_env import TetherFormationVectorEnv

    venv = TetherFormationVectorEnv(3, scenario="halo_deployment")
    obs, _ = venv.reset(seed=0)
    batch, _ = ctl.predict(obs)
    single, _ = ctl.predict(obs[1])
    assert batch.shape == (3, 5) and batch.dtype == np.float32
    # the same law row by row; numpy may pick other (BLAS) kernels for a batch than for one
    # row, so the rows agree to float32 rounding, not bit for bit
    np.testing.assert_allclose(batch[1], single, rtol=1e-5, atol=1e-7)
    assert np.all(np.abs(batch) <= 1.0)


def test_deployment_where_the_paper_law_fails():
    """HaloDeployment over 16 held-out seeds: the paper's exponential law never succeeds (the
    spin falls to zero and a tether goes slack, Fig. 11); the classical controller (tidal
    pumping, spin-limited deployment, spacing damping, braking) succeeds on nearly all (100 of
    100 in the README's table)."""
    res = evaluate(["exponential", "classical"], "HaloDeployment", n_episodes=16, seed=10_000)
    rates = {name: ev.success_rate for name, ev in res.policies.items()}
    assert rates["exponential"] == 0.0
    assert rates["classical"] >= 0.9


def test_spacing_damper_and_braking_are_what_hold_the_deployment():
    """Ablations on 16 tuning seeds: without the differential-reel damper the spacing error
    passes the 20 deg bound.  (On v0 the braking curve was needed too: without it the final
    lengths overshot; on v1, whose reels brake a payout at the fast inward limit, that no
    longer shows on these seeds: worst final error 4.5 m against the 10 m tolerance.)"""
    cfg = load_scenario("halo_deployment")
    runs = {name: evaluate({name: classical.ClassicalController(cfg, **kw)}, "HaloDeployment",
                           n_episodes=16, seed=100).policies[name]
            for name, kw in {"full": {}, "no_damper": {"spacing_gain": 0.0}}.items()}
    full = runs["full"]
    assert full.values("max_spacing_error_deg").max() < 20.0
    assert runs["no_damper"].values("max_spacing_error_deg").max() > 20.0
    target = cfg.task.length_schedule[-1][1][0]
    tol = cfg.success.length_tolerance_fraction * target
    assert full.values("final_target_error_m").max() < tol


def test_static_formation_reels_out_on_its_tension():
    """L2StaticReconfiguration-v1 (no spin): the controller leaves the outward acceleration to
    the env's tension governor, which flies the payout at the tidal tension (l'' up to
    9 n^2 l): it stays taut, reaches the 50 km turnaround by 51.79 days and comes back."""
    res = evaluate(["classical"], "L2StaticReconfiguration", n_episodes=4, seed=100)
    for ep in res.policies["classical"].episodes:
        assert ep.end_reason == "truncated" and ep.min_tension_newton > 0.0
        assert ep.success


V2_TASKS = ("halo_stationkeeping_v2", "halo_deployment_v2", "halo_retrieval_v2",
            "l2_static_reconfiguration_v2")


@pytest.mark.parametrize("task", V2_TASKS)
def test_the_controller_wins_every_v2_task(task):
    """The v2 tasks' target reels and env-held halo: the controller turns its rate command
    into the target l + rate x T the servo runs to and leaves the thrust to the env's loop
    (its own gains).  16 held-out episodes each (the slow test below: 100).  The zero action
    fails every task but the station-keeping, whose only difficulty on v1 was the halo: with
    the halo the env's, holding still keeps the 200 m pair (docs/environments.md); and but
    a few deployments, where the env pumps the spin (measured: 2 of these 16, 5 of 100)."""
    result = evaluate({"classical": "classical", "zero": "zero"}, task,
                      n_episodes=16, seed=10_000)
    assert result.policies["classical"].success_rate == 1.0
    zero = result.policies["zero"].success_rate
    if task == "halo_deployment_v2":
        assert zero <= 0.2
    else:
        assert zero == (1.0 if task == "halo_stationkeeping_v2" else 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("task", V2_TASKS)
def test_the_controller_wins_every_v2_task_on_100_episodes(task):
    """At least 99 of 100 held-out episodes, but 98 on the station-keeping: there the env's
    loop flies the thrust (the controller adds none), and on 1 episode (measured; 2, seeds
    10024 and 10031, at the task's former reel-in pace of 0.5) the parent ends beyond the
    1,000 km of the criterion under the controller's reels; under the zero action's it stays
    within it on all 100."""
    result = evaluate(["classical"], task, n_episodes=100, seed=10_000)
    floor = 0.98 if task == "halo_stationkeeping_v2" else 0.99
    assert result.policies["classical"].success_rate >= floor


@pytest.mark.slow
def test_the_controller_keeps_its_srp_row_on_v2():
    """HaloStationkeepingSRP: 96 % on v1's panel, 95 % on v2's (100 held-out episodes,
    measured; 96 % at the station-keeping's former reel-in pace of 0.5)."""
    result = evaluate(["classical"], "halo_stationkeeping_srp_v2", n_episodes=100, seed=10_000)
    assert result.policies["classical"].success_rate >= 0.95


@pytest.mark.slow
def test_the_v2_tolerances_admit_an_exploring_policy():
    """The controller with Gaussian noise on every action (``classical:noise=std``), 32
    held-out episodes per task.  The v2 reels ask for lengths relative to the schedule, so an
    action error of 0.1 moves the target by 2.5-5 % of the length (span 1.25-1.5) and the
    15-day servo passes ~0.18 of it to the length: at std 0.1 the controller keeps 97-100 %
    of the station-keeping, retrieval and static round trip (measured; over the reel's whole
    range, v2's first design, 0 % on the last two).  The deployment, where the env pumps
    the spin and the action sets the mean length (span 2), keeps 31 % at 0.1 (measured; 100
    % at 0.01, 91 % at 0.03); with the pumping in the action (span 4, no pump) it kept 88 %
    at 0.01 and 0 % at 0.03 (docs/environments.md, "How precise a policy must be")."""
    specs = ["classical:noise=0.01", "classical:noise=0.1"]
    for task in V2_TASKS:
        res = evaluate(specs, task, n_episodes=32, seed=10_000).policies
        assert res[specs[0]].success_rate >= 0.75, (task, res[specs[0]].success_rate)
        rate = res[specs[1]].success_rate
        if task == "halo_deployment_v2":
            assert rate >= 0.2, (task, rate)
        else:
            assert rate >= 0.9, (task, rate)


def test_the_deployments_noise_fragility_is_the_pumping_not_the_reels_asymmetry():
    """Why the deployment admits no exploring policy when the action must pump the spin
    itself (``spin_pump`` off, span 4: the deployment v2's first design; docs/environments.md,
    "How precise a policy must be"): not the reel's fast inward ramp (a reel-in speeds up at
    the hardware's 1e-6 m/s^2, a payout at 2e-10, a ratchet under noise), since with a
    symmetric reel (``max_reel_inward_accel_m_s2`` = the outward 2e-10) the controller with
    action noise of std 0.03 still wins at most 1 of 16 held-out episodes (measured on seeds
    10000-10031: 0 of 32 with the task's reel, 1 of 32 with the symmetric one), but the spin
    the pumping builds: the noisy controller ends below the criterion's 1 n (0.57 and 0.66 n
    mean), the controller itself at 1.9 n."""
    specs = ["classical", "classical:noise=0.03"]
    res = evaluate(specs, "halo_deployment_v2", n_episodes=16, seed=10_000,
                   max_reel_inward_accel_m_s2=2.0e-10, spin_pump=False,
                   reel_target_span=4.0).policies
    clean, noisy = res[specs[0]], res[specs[1]]
    assert clean.success_rate == 1.0
    assert noisy.success_rate <= 1 / 16
    spin = [e.final_spin_nmean for e in noisy.episodes]
    assert np.mean(spin) < 1.0 and np.mean([e.final_spin_nmean for e in clean.episodes]) > 1.5
    assert noisy.failure_counts["spin"] >= 8
