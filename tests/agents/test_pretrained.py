"""The shipped agents load and act on the v1 tasks (the panel test checks their rows)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from tether_gym.agents.evaluate import evaluate
from tether_gym.agents.sb3_policy import SB3Policy

REPO = Path(__file__).resolve().parents[2]
PRETRAINED = REPO / "agents" / "pretrained"
#: the PPO residuals on the classical controller, trained on the v0 tasks
AGENTS = {"HaloDeployment": "halo_deployment_ppo_residual",
          "HaloRetrieval": "halo_retrieval_ppo_residual"}


@pytest.mark.parametrize("short, stem", AGENTS.items())
def test_shipped_agent_loads_and_acts(short, stem):
    meta = json.loads((PRETRAINED / f"{stem}.json").read_text())
    # trained on the v0 task; they read v1's observation through SB3Policy's v0 path
    assert meta["scenario"] == f"TetherGym/{short}-v0" and meta["residual"] == "classical"
    assert (PRETRAINED / f"{stem}.zip").stat().st_size < 1_000_000  # small files
    policy = SB3Policy.load(PRETRAINED / f"{stem}.zip")
    env = gym.make(f"TetherGym/{short}-v1")
    obs, _ = env.reset(seed=10_000)
    action, _ = policy.predict(obs, deterministic=True)
    assert action.shape == env.action_space.shape and np.all(np.abs(action) <= 1.0)
    obs, *_ = env.step(action)
    batch, _ = policy.predict(np.stack([obs, obs]), deterministic=True)
    assert batch.shape == (2, 5) and np.array_equal(batch[0], batch[1])


@pytest.mark.slow
def test_deployment_acceptance():
    """The issue's bar on 100 held-out seeds of HaloDeployment-v1: where the paper's exponential
    law fails (the spin falls below the floor; with v1's tension governor no tether goes slack
    any more), the shipped agent succeeds on at least 90 %."""
    result = evaluate(["exponential", f"{PRETRAINED / AGENTS['HaloDeployment']}.zip"],
                      "HaloDeployment", n_episodes=100, seed=10_000)
    law, agent = result.policies.values()
    assert law.success_rate == 0.0
    assert np.mean(law.values("final_spin_nmean") < 1.0) >= 0.9
    assert agent.success_rate >= 0.9

