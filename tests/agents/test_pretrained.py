"""The shipped agents load and act on the v1 tasks (the panel test checks their rows)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from tether_gym.agents.evaluate import evaluate
from tether_gym.agents.sb3_policy import SB3Policy
from tether_gym.envs import load_scenario
from tether_gym.registration import resolve_scenario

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
    # Two rows of one torch batch may differ in the last float32 digit: which matmul kernel
    # runs (and so the summation order) depends on the CPU and the batch size, so the rows
    # agree to float32 rounding, not bit for bit (seen: -1.1567661e-03 against -1.1567659e-03).
    assert batch.shape == (2, 5)
    np.testing.assert_allclose(batch[0], batch[1], rtol=1e-5, atol=1e-6)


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



#: the v1 agents trained from scratch (no controller underneath), shipped by
#: ``python -m tether_gym.training.benchmark ship RUN`` (the README's "Benchmark"); those of
#: the station-keeping, the deployment and the static round trip acted through agent-side
#: action maps and were dropped with them
SCRATCH = {"HaloRetrieval": "halo_retrieval_ppo"}


@pytest.mark.parametrize("short, stem", SCRATCH.items())
def test_from_scratch_agent_is_shipped_with_its_metadata(short, stem):
    """The zip, its VecNormalize statistics and a sidecar naming the run it came from, the
    committed config that rebuilds it and its held-out success rate."""
    meta = json.loads((PRETRAINED / f"{stem}.json").read_text())
    assert meta["scenario"] == f"TetherGym/{short}-v1" and meta["residual"] is None
    assert meta["algo"] == stem.rsplit("_", 1)[1]
    assert (PRETRAINED / meta["vecnormalize"]).is_file()
    assert (REPO / meta["run"] / "config.yaml").is_file()
    assert meta["train_config"]["config_file"] == f"configs/train/{meta['algo']}.yaml"
    assert 0.0 <= meta["held_out_success_rate"] <= 1.0
    policy = SB3Policy.load(PRETRAINED / f"{stem}.zip")
    env = gym.make(f"TetherGym/{short}-v1")
    obs, _ = env.reset(seed=10_000)
    action, _ = policy.predict(obs, deterministic=True)
    assert action.shape == env.action_space.shape and np.all(np.abs(action) <= 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("short, stem", SCRATCH.items())
def test_from_scratch_agent_reproduces_its_held_out_row(short, stem):
    """``tether-gym evaluate`` on the shipped agent: 100 held-out episodes (seeds 10000-10099)
    give the success rate its run recorded (and the README's benchmark row shows) within the
    cross-machine spread, and the episodes it wins pass every success condition, the 1 m final
    tolerance included.

    The recorded rate was measured on the machine that trained the agent; on an AMD EPYC
    without AVX-512 the retrieval agent gets 92 % (recorded 98 %), with the laws and the
    controller unchanged: these agents are marginal policies of a chaotic system, and the
    last bits of libm and torch decide episodes that end on the edge of a success condition.
    So the rate is checked within the agent's ``SCRATCH_SPREAD_EPISODES`` (its measured move
    plus a margin); on one machine an evaluation repeats bit for bit
    (tests/agents/test_evaluate.py)."""
    from tests.agents.test_panel import SCRATCH_SPREAD_EPISODES

    meta = json.loads((PRETRAINED / f"{stem}.json").read_text())
    result = evaluate([f"{PRETRAINED / stem}.zip"], short, n_episodes=100, seed=10_000)
    (agent,) = result.policies.values()
    assert abs(agent.success_rate - meta["held_out_success_rate"]) \
        <= SCRATCH_SPREAD_EPISODES[stem] / 100 + 1e-12, (agent.success_rate, meta)
    assert agent.success_rate > 0.0
    won = agent.values("success") > 0.5
    # the success section's tolerance, max(1 m, 2 % of the final target)
    cfg = load_scenario(resolve_scenario(f"TetherGym/{short}-v1")[1])
    final = float(np.max(cfg.task.length_schedule[-1][1]))
    tol = max(cfg.success.length_tolerance_m, cfg.success.length_tolerance_fraction * final)
    assert np.all(agent.values("final_length_error_m")[won] <= tol)


@pytest.mark.parametrize("zip_path", sorted(p for p in PRETRAINED.glob("*.zip")
                                             if "_v2_" not in p.stem), ids=lambda p: p.stem)
def test_a_shipped_agent_that_needs_its_statistics_refuses_plain_loading(zip_path):
    """Every agent shipped for v1 acts through observation statistics (and the residuals on
    the classical controller) kept outside its network: plain ``PPO.load`` raises, naming the
    loader, instead of returning a model that silently acts wrongly."""
    from stable_baselines3 import PPO

    from tether_gym.agents.sb3_policy import acts_on_the_env_alone

    meta = json.loads(zip_path.with_suffix(".json").read_text())
    stats = zip_path.parent / meta["vecnormalize"] if meta.get("vecnormalize") else None
    assert not acts_on_the_env_alone(meta, stats)
    with pytest.raises(RuntimeError, match=r"tether_gym\.agents\.sb3_policy\.SB3Policy\.load"):
        PPO.load(zip_path, device="cpu")


#: the agents trained on the v2 tasks by configs/train/ppo_v2.yaml (the v2 recipe): they act
#: on the env alone, so plain ``PPO.load`` is the agent
V2_AGENTS = {"HaloRetrieval": "halo_retrieval_v2_ppo",
             "HaloStationkeeping": "halo_stationkeeping_v2_ppo",
             "L2StaticReconfiguration": "l2_static_reconfiguration_v2_ppo",
             "HaloDeployment": "halo_deployment_v2_ppo"}
#: the project's success goals: 90 %, and 50 % on the deployment
V2_GOALS = {"HaloDeployment": 0.5}


def _plain_episodes(stem: str, env_id: str, seeds) -> list[bool]:
    from stable_baselines3 import PPO

    model = PPO.load(PRETRAINED / f"{stem}.zip", device="cpu")
    env = gym.make(env_id)
    out = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        out.append(bool(info["is_success"]))
    return out


@pytest.mark.parametrize("short, stem", V2_AGENTS.items())
def test_a_v2_agent_loads_the_standard_way(short, stem):
    """``PPO.load(zip)`` with no wrapper, no statistics file and nothing from this project
    but the env: the shipped v2 agent's first held-out episodes succeed."""
    meta = json.loads((PRETRAINED / f"{stem}.json").read_text())
    assert meta["scenario"] == f"TetherGymPreview/{short}-v2" and meta["vecnormalize"] is None
    assert not (PRETRAINED / f"{stem}.vecnormalize.pkl").exists()
    assert all(_plain_episodes(stem, meta["scenario"], [10_000, 10_001]))


@pytest.mark.slow
@pytest.mark.parametrize("short, stem", V2_AGENTS.items())
def test_a_v2_agent_succeeds_on_seeds_no_tuning_touched(short, stem):
    """32 episodes on seeds 731000-731031, which no tuning of the env or of the recipe
    used, through plain ``PPO.load``: at least 90 % succeed, 50 % on the deployment (the
    success goals)."""
    wins = _plain_episodes(stem, f"TetherGymPreview/{short}-v2", range(731_000, 731_032))
    assert np.mean(wins) >= V2_GOALS.get(short, 0.9), np.mean(wins)
