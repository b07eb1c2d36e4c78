"""Issue 10 part 4: the governor's reel-in pace (actuators.governor_reel_in_pace) on random /
bang-bang reel commands with zero thrust, 100 episodes per task (seeds 0-99, as
tests/envs/test_governor.py), and the classical controller under it (20 validation seeds).

Measured 2026-12-17 (slack_tether of 100, random / bang-bang), static round trip:
  pace 1: 0 / 0 (no collision); 1.1: 0 / 5; 1.25: 30 / 50; 1.5: 94 / 94 (1 collision);
  2: 87 / 77 (8 / 18 collisions); off (hardware limit): 44 / 43 (40 / 44 collisions).
  classical, seeds 5000-5019: 0 % at pace 1 (final length 1-2 km short), 100 % at 1.1 and up.
Halo tasks at pace 1: station-keeping and retrieval 0 / 0, deployment 0 / 1; classical 100 %
on each (seeds 5000-5019).
Run from the repository root: python results/scouting/s13/l2_reel_in_pace.py [PACE ...]
"""

import sys

sys.path.insert(0, "tests/envs")

from test_governor import end_reasons  # noqa: E402

from tether_gym.agents.evaluate import evaluate  # noqa: E402

SCENARIOS = ("l2_static_reconfiguration", "halo_stationkeeping", "halo_deployment",
             "halo_retrieval")
for pace in [float(x) for x in sys.argv[1:]] or [1.0]:
    for scenario in SCENARIOS:
        for mode in ("random", "bang"):
            print(scenario, pace, mode,
                  dict(end_reasons(scenario, mode, governor_reel_in_pace=pace)), flush=True)
        res = evaluate(["classical"], scenario, 20, 5000, governor_reel_in_pace=pace)
        print(res.to_markdown(), flush=True)
