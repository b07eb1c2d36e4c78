"""HaloRetrieval-v2's integrator tolerance (``physics.rtol`` / ``atol``) against a much tighter one.

The retrieval spins up 100x, so its steps cost the most, and its v2 integrates at rtol 1e-8
instead of the default 1e-10.  The claim that makes this harmless:
over whole episodes, under the actions exploring and trained policies produce (zero, held
uniform, saturated and flipped every step, correlated), every quantity the success criterion
reads (the lengths at the waypoints and at the end, the episode's worst plane, spacing and
halo errors) stays within 1 % of its tolerance of the same episode integrated at rtol 1e-12,
the spin within 1e-3 relative, the episode ends on the same step with the same outcome, and
the return moves by less than 1e-4 of the success bonus.  The budgets come from the task's
``success`` section.
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_gym.envs import load_scenario
from tether_gym.envs.vector_env import TetherFormationVectorEnv

B = 8
#: what the success criterion reads: the lengths (at the waypoints and the end), and the
#: episode's worst plane, spacing and halo errors; the spin for its floor
KEYS = ("tether_length_m", "episode_max_phi_deviation_deg", "episode_max_spacing_error_deg",
        "episode_max_halo_deviation_km", "spin_nmean")


def _actions(n_steps: int, n: int, seed: int) -> np.ndarray:
    """(steps, B, n + 3) actions: episodes 0-1 zero, 2-3 uniform held 20 steps, 4-5 saturated
    and redrawn every step, 6-7 an Ornstein-Uhlenbeck process (time constant 10 steps, std 0.6)."""
    rng = np.random.default_rng(seed)
    a = np.zeros((n_steps, B, n + 3), np.float32)
    for k in range(n_steps):
        if k % 20 == 0:
            held = rng.uniform(-1.0, 1.0, (2, n + 3))
        a[k, 2:4] = held
        a[k, 4:6] = rng.choice([-1.0, 1.0], (2, n + 3))
    x = np.zeros((2, n + 3))
    for k in range(n_steps):
        x += -x / 10.0 + np.sqrt(2.0 / 10.0) * 0.6 * rng.normal(size=x.shape)
        a[k, 6:8] = np.clip(x, -1.0, 1.0)
    return a


def _episodes(scenario: str, actions: np.ndarray, **physics) -> dict:
    env = TetherFormationVectorEnv(B, scenario=scenario, autoreset_mode=AutoresetMode.DISABLED,
                                   **({"physics": physics} if physics else {}))
    env.reset(seed=11)
    rec = {k: np.full((len(actions), B), np.nan) for k in KEYS}
    ret = np.zeros(B)
    end_step = np.full(B, len(actions))
    success = np.zeros(B, dtype=bool)
    done = np.zeros(B, dtype=bool)
    for k, a in enumerate(actions):
        _, r, term, trunc, info = env.step(a)
        live = ~done
        ret[live] += r[live]
        for key in KEYS:
            v = np.asarray(info[key], dtype=float)
            if v.ndim == 2:  # per tether: the criterion reads each; keep the worst difference
                rec.setdefault(f"{key}_per_tether", np.full((len(actions),) + v.shape, np.nan))
                rec[f"{key}_per_tether"][k, live] = v[live]
                v = v.mean(axis=1)
            rec[key][k, live] = v[live]
        ended = live & (term | trunc)
        end_step[ended] = k
        success[ended] = np.asarray(info["is_success"])[ended]
        done |= term | trunc
        if done.all():
            break
    return {"rec": rec, "return": ret, "end": end_step, "success": success,
            "cfg": env.config}


@pytest.mark.parametrize("seed", [5, pytest.param(6, marks=pytest.mark.slow),
                                  pytest.param(7, marks=pytest.mark.slow)])
def test_the_retrievals_tolerance_keeps_the_success_quantities_within_budget(seed):
    scenario = "halo_retrieval_v2"
    cfg = load_scenario(scenario)
    n = cfg.n_tethers
    steps = int(round(cfg.task.horizon_days / cfg.task.control_interval_days))
    actions = _actions(steps, n, seed=seed)
    task = _episodes(scenario, actions)
    tight = _episodes(scenario, actions, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(task["end"], tight["end"])
    np.testing.assert_array_equal(task["success"], tight["success"])
    s = cfg.success
    dt = cfg.task.control_interval_days

    def length_tol(target_m):
        return max(s.length_tolerance_m, s.length_tolerance_fraction * np.min(target_m))

    # the lengths where the criterion reads them: at the first control step at or after each
    # intermediate waypoint (step k ends on day (k + 1) dt), and at the end (the last one)
    schedule = cfg.task.length_schedule
    checks = [(int(np.ceil(t / dt - 1e-9)) - 1, length_tol(np.asarray(ls, dtype=float)))
              for t, ls in schedule[1:-1]]
    final_tol = length_tol(np.asarray(schedule[-1][1], dtype=float))
    length = np.max(np.abs(task["rec"]["tether_length_m_per_tether"]
                           - tight["rec"]["tether_length_m_per_tether"]), axis=-1)
    for step, tol in checks:
        err = np.nanmax(length[step])
        assert err <= 0.01 * tol, f"waypoint length on step {step} differs by {err:.3g} m"
    err = max(length[e, i] for i, e in enumerate(task["end"]))
    assert err <= 0.01 * final_tol, f"{scenario}: final length differs by {err:.3g} m"
    budgets = {"episode_max_phi_deviation_deg": 0.01 * s.max_phi_deviation_deg,
               "episode_max_spacing_error_deg": 0.01 * s.max_spacing_error_deg,
               "episode_max_halo_deviation_km": 0.01 * s.halo_tolerance_km}
    for key, budget in budgets.items():
        err = np.nanmax(np.abs(task["rec"][key] - tight["rec"][key]))
        assert err <= budget, f"{scenario}: {key} differs by {err:.3g} (budget {budget:.3g})"
    # the spin enters the criterion through its floor (min_final_spin_nmean) and the reward
    # through target_spin_nmean, both far below the spun-up retrieval: a relative budget
    spin_rel = np.nanmax(np.abs(task["rec"]["spin_nmean"] - tight["rec"]["spin_nmean"])
                         / np.abs(tight["rec"]["spin_nmean"]))
    assert spin_rel <= 1e-3, f"{scenario}: spin differs by {spin_rel:.3g} relative"
    dret = np.max(np.abs(task["return"] - tight["return"]))
    assert dret <= 1e-4 * cfg.reward.success_bonus, f"{scenario}: return moves by {dret:.3g}"


def test_the_retrieval_runs_at_a_looser_tolerance_than_the_default():
    # the claim above is what allows this task, and only this one, to loosen the default
    v2, v1 = load_scenario("halo_retrieval_v2").physics, load_scenario("halo_retrieval").physics
    assert (v2.rtol, v2.atol) == (1e-8, 1e-11)
    assert (v1.rtol, v1.atol) == (1e-10, 1e-13)
