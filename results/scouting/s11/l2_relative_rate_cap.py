"""Issue 10, part 4: L2StaticReconfiguration under random / bang-bang reels (zero thrust, 100
episodes each) with a relative reel-rate cap |l'| <= l'_max l / l_ref emulated on the commands.

Measured 2026-12-16 (slack share, random / bang-bang): both directions, l_ref = 10 km: 38 / 31 %
(plus 41 / 56 % collisions); 50 km: 4 / 2 %.  Reel-ins only: 20 km: 49 / 42 %; 50 km: 18 / 10 %.
Run from the repository root: python results/scouting/s11/l2_relative_rate_cap.py
"""

import collections

import numpy as np
from gymnasium.vector import AutoresetMode

from tether_gym.envs.vector_env import TetherFormationVectorEnv

EPISODES = 100


def end_reasons(mode: str, l_ref_m: float, inward_only: bool, seed: int = 0):
    venv = TetherFormationVectorEnv(EPISODES, scenario="l2_static_reconfiguration",
                                    autoreset_mode=AutoresetMode.DISABLED)
    rng = np.random.default_rng(seed)
    venv.reset(seed=seed)
    lengths = np.full((EPISODES, 2), 10_000.0)
    done = np.zeros(EPISODES, dtype=bool)
    reasons = [""] * EPISODES
    while not done.all():
        a = np.zeros((EPISODES, 5))
        if mode == "random":
            a[:, :2] = rng.uniform(-1.0, 1.0, (EPISODES, 2))
        else:
            a[:, :2] = rng.choice([-1.0, 1.0], (EPISODES, 2))
        cap = np.minimum(1.0, lengths / l_ref_m)
        a[:, :2] = np.clip(a[:, :2], -cap, 1.0 if inward_only else cap)
        _, _, term, trunc, info = venv.step(a)
        lengths = info["tether_length_m"]
        for i in np.flatnonzero((term | trunc) & ~done):
            reasons[i] = info["termination_reason"][i] or "truncated"
        done |= term | trunc
    return collections.Counter(reasons)


for inward_only, refs in ((False, (10_000.0, 50_000.0)), (True, (20_000.0, 50_000.0))):
    for l_ref in refs:
        for mode in ("random", "bang"):
            print("reel-ins only" if inward_only else "both", l_ref, mode,
                  dict(end_reasons(mode, l_ref, inward_only)), flush=True)
