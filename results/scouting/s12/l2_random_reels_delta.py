"""Issue 10: uniform random and bang-bang reels with zero thrust, as the env's rate commands
and through the rate-change map (``reel_action: delta``, agents/reel_delta.py).

    python results/scouting/s12/l2_random_reels_delta.py [scenario] [episodes]

Session-10 output (L2StaticReconfiguration, 100 episodes, seeds 10000-10099):

    random rate   slack_tether 43, subsatellite_collision 43, truncated 14
    random delta  truncated 95, slack_tether 5
    bang   rate   slack_tether 46, subsatellite_collision 43, truncated 11
    bang   delta  truncated 97, slack_tether 3
"""

from __future__ import annotations

import sys
from collections import Counter

import numpy as np
from gymnasium.vector import AutoresetMode

from tether_gym.agents.reel_delta import ReelDeltaActions
from tether_gym.envs.vector_env import TetherFormationVectorEnv


def main(scenario: str = "l2_static_reconfiguration", episodes: int = 100) -> None:
    for kind in ("random", "bang"):
        for mode in ("rate", "delta"):
            venv = TetherFormationVectorEnv(episodes, scenario=scenario,
                                            autoreset_mode=AutoresetMode.DISABLED)
            reel = ReelDeltaActions(venv.config)
            obs, _ = venv.reset(seed=10_000)
            rng = np.random.default_rng(1)
            n = venv.config.n_tethers
            done = np.zeros(episodes, dtype=bool)
            ends: Counter[str] = Counter()
            while not done.all():
                a = rng.uniform(-1.0, 1.0, (episodes, n + 3))
                a[:, n:] = 0.0
                if kind == "bang":
                    a = np.sign(a)
                if mode == "delta":
                    a = reel.to_env(obs, a)
                obs, _, term, trunc, info = venv.step(np.clip(a, -1.0, 1.0))
                for i in np.flatnonzero((term | trunc) & ~done):
                    ends[str(info["termination_reason"][i]) if term[i] else "truncated"] += 1
                done |= term | trunc
            print(f"{kind:6s} {mode:5s}", ", ".join(f"{k} {v}" for k, v in ends.most_common()))


if __name__ == "__main__":
    main(*(sys.argv[1:2] or []), *(int(a) for a in sys.argv[2:3]))
