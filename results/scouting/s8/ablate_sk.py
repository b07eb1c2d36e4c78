"""Which half of a from-scratch HaloStationkeeping agent breaks the spacing: its reels or its
thrust?  The benchmark's PPO seed-1 model, on the validation seeds 5000-5031, with one half of
its action replaced by zero (the zero policy holds the spacing and the lengths and fails only
on the halo).  Run from the repository root: python results/scouting/s8/ablate_sk.py RUN_DIR"""

import sys
from pathlib import Path

import numpy as np

from tether_gym.agents.base import Policy
from tether_gym.agents.evaluate import evaluate
from tether_gym.agents.sb3_policy import SB3Policy
from tether_gym.envs import load_scenario


class Masked(Policy):
    def __init__(self, base, mask):
        super().__init__(load_scenario("halo_stationkeeping"))
        self.base, self.mask = base, np.asarray(mask, float)

    def act(self, obs, deterministic=True):
        return self.base.act(obs, deterministic) * self.mask


run = Path(sys.argv[1])
ppo = SB3Policy.load(run / "model.zip")
policies = {"ppo": ppo, "ppo reels, zero thrust": Masked(ppo, [1, 1, 0, 0, 0]),
            "zero reels, ppo thrust": Masked(ppo, [0, 0, 1, 1, 1]),
            "zero reels, ppo in-plane thrust": Masked(ppo, [0, 0, 1, 1, 0])}
result = evaluate(policies, "HaloStationkeeping", n_episodes=32, seed=5000)
print(result.to_markdown(mission=True))
