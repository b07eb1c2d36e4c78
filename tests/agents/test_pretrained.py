"""The shipped agents load and act, and the README's tables are what they give."""

from __future__ import annotations

import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents.evaluate import evaluate
from agents.sb3_policy import SB3Policy

REPO = Path(__file__).resolve().parents[2]
PRETRAINED = REPO / "agents" / "pretrained"
AGENTS = {"HaloDeployment": "halo_deployment_ppo", "HaloRetrieval": "halo_retrieval_ppo"}


@pytest.mark.parametrize("short, stem", AGENTS.items())
def test_shipped_agent_loads_and_acts(short, stem):
    meta = json.loads((PRETRAINED / f"{stem}.json").read_text())
    assert meta["scenario"] == f"TetherGym/{short}-v0" and meta["residual"] == "classical"
    assert (PRETRAINED / f"{stem}.zip").stat().st_size < 1_000_000  # small files
    policy = SB3Policy.load(PRETRAINED / f"{stem}.zip")
    env = gym.make(f"TetherGym/{short}-v0")
    obs, _ = env.reset(seed=10_000)
    action, _ = policy.predict(obs, deterministic=True)
    assert action.shape == env.action_space.shape and np.all(np.abs(action) <= 1.0)
    obs, *_ = env.step(action)
    batch, _ = policy.predict(np.stack([obs, obs]), deterministic=True)
    assert batch.shape == (2, 5) and np.array_equal(batch[0], batch[1])


def readme_table(short: str) -> str:
    text = (REPO / "README.md").read_text()
    match = re.search(rf"<!-- eval:{short} start -->\n(.*?)\n<!-- eval:{short} end -->", text,
                      re.DOTALL)
    assert match, f"README has no eval:{short} markers"
    return match.group(1).strip()


@pytest.mark.slow
@pytest.mark.parametrize("short, stem", AGENTS.items())
def test_readme_table_is_regenerated_by_its_command(short, stem, monkeypatch):
    """The README's table equals a fresh run of the command printed above it."""
    monkeypatch.chdir(REPO)  # the agent's label is its path as given on the command line
    policies = ["exponential", "classical", f"agents/pretrained/{stem}.zip"]
    result = evaluate(policies, short, n_episodes=100, seed=10_000)
    assert result.to_markdown().strip() == readme_table(short)


@pytest.mark.slow
def test_deployment_acceptance():
    """The issue's bar on 100 held-out seeds: where the paper's exponential law fails (the
    spin falls below the floor, a tether goes slack before the deployment ends), the shipped
    agent succeeds on at least 90 %."""
    result = evaluate(["exponential", f"{PRETRAINED / AGENTS['HaloDeployment']}.zip"],
                      "HaloDeployment", n_episodes=100, seed=10_000)
    law, agent = result.policies.values()
    assert law.success_rate == 0.0
    assert law.end_reasons["slack_tether"] >= 50
    assert all(e.time_days < 446.18 for e in law.episodes if e.end_reason == "slack_tether")
    assert np.mean(law.values("final_spin_n") < 1.0) >= 0.9
    assert agent.success_rate >= 0.9
