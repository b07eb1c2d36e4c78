"""Why the static round trip's best from-scratch agents lose the spacing (session 12, s14).

Prints, on the 32 validation episodes (seeds 5000-5031) of L2StaticReconfiguration:
- the classical controller with its differential-reeling damper (spacing_gain 4) and without
  it (0), and zero action: their worst spacing error, so whether the task needs a damper;
- s13's tracking-and-waypoint agent (021917's 1e7-step checkpoint) as trained, and with its
  two reel actions replaced by their mean before the rate-change map (a symmetric policy
  built from it): the spacing, the waypoint and the final lengths.

    python results/scouting/s14/l2_spacing_anatomy.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tether_gym.agents.classical import ClassicalController
from tether_gym.agents.evaluate import evaluate
from tether_gym.agents.sb3_policy import SB3Policy
from tether_gym.envs import load_scenario

ROOT = Path(__file__).resolve().parents[3]
RUN = ROOT / "results/scouting/s13/L2StaticReconfiguration__ppo__0__20261217-021917"


def symmetrised(policy: SB3Policy) -> SB3Policy:
    predict = policy.model.predict

    def mean_reels(z, *args, **kwargs):
        act, state = predict(z, *args, **kwargs)
        act = np.array(act)
        act[..., :2] = act[..., :2].mean(axis=-1, keepdims=True)
        return act, state

    policy.model.predict = mean_reels
    return policy


def main() -> None:
    cfg = load_scenario("l2_static_reconfiguration")
    ckpt = RUN / "checkpoints/model_10000000_steps.zip"
    policies = {
        "classical (damper 4)": ClassicalController(cfg, spacing_gain=4.0),
        "classical (no damper)": ClassicalController(cfg, spacing_gain=0.0),
        "zero": "zero",
        "s13 agent, 1e7": SB3Policy.load(ckpt, cfg),
        "s13 agent, mean reels": symmetrised(SB3Policy.load(ckpt, cfg)),
    }
    result = evaluate(policies, "L2StaticReconfiguration", n_episodes=32, seed=5000)
    print("| policy | success | worst spacing error (deg) | median of each episode's worst | "
          "waypoint lengths, median (km) | final lengths, median (km) |")
    print("|---|---|---|---|---|---|")
    for name, ev in result.policies.items():
        eps = ev.episodes
        spacing = np.array([e.max_spacing_error_deg for e in eps])
        wp = np.median([np.ravel(e.waypoint_lengths_m) for e in eps], axis=0) / 1e3
        final = np.median([np.ravel(e.final_tether_length_m) for e in eps], axis=0) / 1e3
        print(f"| {name} | {100 * ev.success_rate:.0f} % | {spacing.max():.2f} | "
              f"{np.median(spacing):.2f} | {', '.join(f'{x:.1f}' for x in wp)} | "
              f"{', '.join(f'{x:.2f}' for x in final)} |")


if __name__ == "__main__":
    main()
