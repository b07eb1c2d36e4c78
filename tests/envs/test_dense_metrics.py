"""The env's out-of-plane metric is the dense maximum over the trajectory, not a sample of it.

HaloRetrieval-v1 (500 -> 50 m, spinning up from 30 n to ~3100 n) is flown with the paper's
exponential law for one seed.  Every control interval's reel segment (l, l', l'' at the
interval's start; l'' is constant within an interval, thrust is 0) and the state at its start
are recorded from the env, and each interval is integrated again by the physics core's scipy
reference propagator (:func:`~tether_gym.physics.integrate.propagate_reference`, DOP853 at
rtol 1e-12, tighter than the env's 1e-10) with ~200 output points per revolution.  The true
max |phi - 90 deg| = asin |u_z| over the episode and over each interval is then compared with
the env's ``info["episode_max_phi_deviation_deg"]`` and ``info["max_phi_deviation_deg"]``
(the issue's bar: 0.005 deg), and with what the control instants alone would give.

Each interval restarts from the env's own state at its start: at 3000 n the spin phase is
sensitive (two integrations of the whole episode at rtol 1e-10 and 1e-12 end 0.13 apart in
u), so a reference flown from the first state alone would not be the env's trajectory late in
the episode; restarting keeps it within ~1e-5 of it (checked here), which isolates the
quantity under test: the extremes between the control instants.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import tether_gym  # noqa: F401  (registers the ids)
from tether_gym.agents.evaluate import make_policy
from tether_gym.physics.integrate import propagate_reference
from tether_gym.physics.laws import SEG_POLY, LengthLaw, eval_segments

TOL_DEG = 0.005  # the bar
POINTS_PER_REVOLUTION = 200  # sampling error <~ 1e-3 deg at ~7 deg (measured: 1.1e-3 worst)
MIN_POINTS = 50
SEED = 0


class ReelSegmentLaw(LengthLaw):
    """One control interval of the env's reel actuator: l = l0 + l0' dt + l'' dt^2 / 2 per
    tether (compiled polynomial segments, the same rows the env's kernel builds)."""

    def __init__(self, t0: float, l0, ld0, ldd):
        self.seg = np.zeros((len(l0), 5))
        self.seg[:, 0] = SEG_POLY
        self.seg[:, 1] = t0
        self.seg[:, 2] = l0
        self.seg[:, 3] = ld0
        self.seg[:, 4] = ldd

    @property
    def n_tethers(self) -> int:
        return self.seg.shape[0]

    def evaluate(self, tau: float):
        n = self.n_tethers
        l, ld, ldd = np.empty(n), np.empty(n), np.empty(n)
        eval_segments(self.seg, float(tau), l, ld, ldd)
        return l, ld, ldd

    def pieces(self, t0: float, t1: float):
        return [(t0, t1, self.seg)]


def _phi_dev_deg(y: np.ndarray, n: int) -> np.ndarray:
    """max over the tethers of |phi_i - 90 deg| = asin |u_z,i| [deg], per row of y (T, 6+6N)."""
    uz = np.abs(y[:, [6 + 6 * i + 2 for i in range(n)]]).max(axis=1)
    return np.degrees(np.arcsin(np.minimum(uz, 1.0)))


@pytest.fixture(scope="module")
def retrieval():
    env = gym.make("TetherGym/HaloRetrieval-v1")
    policy = make_policy("exponential", env.unwrapped.config)
    obs, info = env.reset(seed=SEED)
    snap = env.unwrapped.physics_state
    mu = snap.mass_ratios
    n = mu.size
    intervals = []  # (t0, t1, y0, l0, ld0, ldd, spin at t0 [n], y1)
    env_interval = []  # info["max_phi_deviation_deg"] of each interval
    ctrl = [float(np.abs(info["phi_deviation_deg"]).max())]  # at the control instants
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        assert np.all(action[n:] == 0.0)  # the law never thrusts: the parent force is 0
        before = env.unwrapped.physics_state
        spin = info["spin_nmean"]
        obs, _, terminated, truncated, info = env.step(action)
        after = env.unwrapped.physics_state
        intervals.append((before.time_tau, after.time_tau, before.y, before.length,
                          before.rate, after.reel_accel, spin, after.y))
        env_interval.append(info["max_phi_deviation_deg"])
        ctrl.append(float(np.abs(info["phi_deviation_deg"]).max()))
        if terminated or truncated:
            break
    assert truncated and not terminated, info["termination_reason"]
    env.close()
    # dense re-integration, interval by interval
    dense = []
    end_err = 0.0
    for t0, t1, y0, l0, ld0, ldd, spin, y1 in intervals:
        revolutions = (abs(spin) + 1.0) * (t1 - t0) / (2.0 * math.pi)  # inertial rate theta'+1
        m = max(MIN_POINTS, int(POINTS_PER_REVOLUTION * revolutions) + 2)
        traj = propagate_reference(y0, (t0, t1), ReelSegmentLaw(t0, l0, ld0, ldd), mu,
                                   rtol=1e-12, atol=1e-14, t_eval=np.linspace(t0, t1, m),
                                   detect_slack=False)
        dense.append(float(_phi_dev_deg(traj.y, n).max()))
        end_err = max(end_err, float(np.abs(traj.y[-1] - y1).max()))
    return {"env_episode": info["episode_max_phi_deviation_deg"],
            "env_interval": np.array(env_interval), "dense_interval": np.array(dense),
            "ctrl": np.array(ctrl), "end_err": end_err, "final_spin_nmean": info["spin_nmean"],
            "final_length_m": info["tether_length_m"], "steps": len(intervals)}


def test_reference_reproduces_the_env_trajectory(retrieval):
    """The recorded segments and start states are the env's: each re-integrated interval ends
    on the env's next control state, and the episode reaches the fast spin of the paper."""
    assert retrieval["steps"] == 460
    assert retrieval["end_err"] < 1e-4, retrieval["end_err"]  # measured 1.4e-5 (rtol 1e-10)
    assert retrieval["final_spin_nmean"] > 2500.0  # measured 3127 n
    np.testing.assert_allclose(retrieval["final_length_m"], 50.0, atol=0.5)


def test_episode_max_phi_deviation_is_the_dense_maximum(retrieval):
    """info["episode_max_phi_deviation_deg"] = the true max over the trajectory (0.005 deg),
    while the control instants alone miss it by more than that."""
    env_value = retrieval["env_episode"]
    dense = float(retrieval["dense_interval"].max())
    at_instants = float(retrieval["ctrl"].max())
    print(f"episode max |phi - 90 deg|: env {env_value:.6f}, dense {dense:.6f}, control "
          f"instants {at_instants:.6f} deg")
    assert abs(env_value - dense) <= TOL_DEG, (env_value, dense)  # measured 8e-6 deg
    assert dense - at_instants > TOL_DEG, (dense, at_instants)  # measured 0.0139 deg


def test_interval_max_phi_deviation_is_the_dense_maximum(retrieval):
    """Every interval's info["max_phi_deviation_deg"] = the true max over that interval, up to
    8 revolutions of the tethers a day at the end (the ends of an interval miss up to ~6 deg)."""
    env_i = retrieval["env_interval"]
    dense_i = retrieval["dense_interval"]
    ctrl = retrieval["ctrl"]
    err = np.abs(env_i - dense_i)
    k = int(err.argmax())
    assert err[k] <= TOL_DEG, (k, env_i[k], dense_i[k])  # measured 1.1e-3 deg worst
    # what the ends of each interval alone would say
    missed = dense_i - np.maximum(ctrl[:-1], ctrl[1:])
    assert missed.min() >= -TOL_DEG
    assert missed.max() > 1.0, missed.max()  # measured 5.78 deg
