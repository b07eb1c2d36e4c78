"""The static round trip's lengths per validation episode for a run's best validation model
(session 14, s16): each tether's length at the 50 km waypoint and at the end (km), the worst
spacing error (deg) and success, on seeds 5000-5031.

    python results/scouting/s16/l2_final_lengths.py RUN_DIR
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from tether_gym.agents.evaluate import evaluate
from tether_gym.agents.sb3_policy import SB3Policy
from tether_gym.envs import load_scenario


def main(run: Path) -> None:
    cfg = load_scenario("l2_static_reconfiguration")
    policy = SB3Policy.load(run / "best_model.zip", cfg)
    ev = evaluate({"best": policy}, "L2StaticReconfiguration", n_episodes=32, seed=5000)
    ev = ev.policies["best"]
    print(f"{run.name}, best validation model: {100 * ev.success_rate:.0f} % of 32\n")
    print("| seed | waypoint lengths (km) | final lengths (km) | worst spacing (deg) | success |")
    print("|---|---|---|---|---|")
    for k, e in enumerate(ev.episodes):
        wp = ", ".join(f"{x / 1e3:.2f}" for x in np.ravel(e.waypoint_lengths_m))
        fin = ", ".join(f"{x / 1e3:.2f}" for x in np.ravel(e.final_tether_length_m))
        print(f"| {5000 + k} | {wp} | {fin} | {e.max_spacing_error_deg:.1f} | {e.success} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
