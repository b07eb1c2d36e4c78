"""``info["cost"]``: the constraint violations of a step, as Safety-Gymnasium defines a cost.

Each term (``core.COST_KEYS``) is 1 on a step whose interval violated its constraint: a
tension below ``actuators.governor_min_tension_newton``, a separation below
``termination.min_separation_m``, a halo deviation beyond ``success.halo_tolerance_km``;
``info["cost"]`` is their sum.  The definition does not depend on the reel governor, so a
constrained-RL method and the governor can be compared on it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_gym.agents.classical import ClassicalController
from tether_gym.envs import core
from tether_gym.envs.formation_env import TetherFormationEnv
from tether_gym.envs.sb3 import SB3VecEnv
from tether_gym.envs.vector_env import TetherFormationVectorEnv

B = 4


def _episode_costs(env, policy, seed: int = 10_000) -> dict:
    """Per episode of the batch: summed cost terms, success, termination reason."""
    obs, _ = env.reset(seed=seed)
    ended = np.zeros(env.num_envs, dtype=bool)
    total = np.zeros((env.num_envs, len(core.COST_KEYS) + 1))
    success = np.zeros(env.num_envs, dtype=bool)
    reason = np.full(env.num_envs, "", dtype=object)
    while not ended.all():
        obs, _, term, trunc, info = env.step(policy(obs))
        live = ~ended
        row = np.stack([info[k] for k in (*core.COST_KEYS, "cost")], axis=1)
        total[live] += row[live]
        success[live] = info["is_success"][live]
        reason[live] = info["termination_reason"][live]
        ended |= term | trunc
    return {"cost": total, "success": success, "reason": reason}


@pytest.mark.parametrize("task", ["halo_retrieval", "halo_stationkeeping_v2",
                                  "l2_static_reconfiguration_v2", "halo_deployment_v2"])
def test_the_controllers_successful_episodes_cost_nothing(task):
    env = TetherFormationVectorEnv(B, scenario=task, autoreset_mode=AutoresetMode.DISABLED)
    ctl = ClassicalController(env.config)
    res = _episode_costs(env, lambda o: ctl.predict(o)[0])
    assert res["success"].all(), res
    assert not res["cost"].any(), res["cost"]


def test_a_slack_tether_costs_on_its_step():
    """HaloDeployment v2 with random reel targets held 20 steps: the episodes that slacken
    (3 of 16 measured; tests/envs/test_actions.py) pay cost_tension on their last step; the
    cost is the terms' sum."""
    env = TetherFormationVectorEnv(16, scenario="halo_deployment_v2",
                                   autoreset_mode=AutoresetMode.DISABLED)
    rng = np.random.default_rng(0)
    held = {}

    def policy(obs):
        if "a" not in held or rng.random() < 1 / 20:
            held["a"] = rng.uniform(-1, 1, (16, 5)).astype(np.float32)
        return held["a"]

    res = _episode_costs(env, policy)
    slack = res["reason"] == "slack_tether"
    assert slack.sum() >= 1, res["reason"]
    assert np.all(res["cost"][slack, 0] >= 1.0)
    np.testing.assert_allclose(res["cost"][:, :3].sum(axis=1), res["cost"][:, 3])


def test_a_lost_halo_costs_every_step_beyond_the_limit():
    """HaloStationkeeping v2 with the env's loop off (thrust_command 'direct') and the zero
    action: the injection errors take the parent past the 1,000 km of the mission's limit
    58-61 steps before the 10,000 km termination (measured); each of those steps costs 1."""
    env = TetherFormationVectorEnv(4, scenario="halo_stationkeeping_v2",
                                   thrust_command="direct",
                                   autoreset_mode=AutoresetMode.DISABLED)
    res = _episode_costs(env, lambda o: np.zeros((4, 5), np.float32))
    assert (res["reason"] == "halo_deviation").all(), res["reason"]
    assert np.all(res["cost"][:, 2] >= 30), res["cost"]
    assert not res["success"].any()


def test_a_separation_below_the_floor_costs():
    env = TetherFormationEnv(scenario="halo_stationkeeping_v2", min_separation_m=1e6)
    env.reset(seed=0)
    *_, term, _, info = env.step(np.zeros(5, np.float32))
    assert term and info["termination_reason"] == "subsatellite_collision"
    assert info["cost_separation"] == 1.0 and info["cost"] >= 1.0


def test_every_env_carries_the_same_cost():
    """The scalar env, the vector env (Gymnasium's), SB3's VecEnv and gym.make give the same
    cost keys and values on the same episode (the project's kernel: exactly)."""
    kw = dict(thrust_command="direct")
    scalar = TetherFormationEnv(scenario="halo_stationkeeping_v2", **kw)
    vec = TetherFormationVectorEnv(1, scenario="halo_stationkeeping_v2", **kw)
    sb3 = SB3VecEnv("halo_stationkeeping_v2", 1, **kw)
    made = gym.make("TetherGymPreview/HaloStationkeeping-v2", **kw)
    scalar.reset(seed=5)
    vec.reset(seed=5)
    made.reset(seed=5)
    sb3.seed(5)
    sb3.reset()
    a = np.zeros(5, np.float32)
    for _ in range(300):
        *_, t1, _, i1 = scalar.step(a)
        *_, i2 = vec.step(a[None])
        *_, i3 = sb3.step(a[None])
        *_, i4 = made.step(a)
        for key in (*core.COST_KEYS, "cost"):
            assert i1[key] == i2[key][0] == i3[0][key] == i4[key], key
            assert isinstance(i1[key], float)
        if t1:
            break
    assert i1["cost_halo"] == 1.0  # the halo was lost: the comparison saw a cost
