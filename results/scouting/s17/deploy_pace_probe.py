"""HaloDeployment: does a reel-in pace (as on L2StaticReconfiguration) keep the classical
controller's pumping, and does it stop zero-mean noise on rate commands from ratcheting the
tethers to the floor?  32 validation episodes (seeds 5000-5031) each."""
import sys

from tether_gym.agents.evaluate import evaluate

SEEDS = 5000
N = int(sys.argv[1]) if len(sys.argv) > 1 else 32
for pace in (None, 0.5, 1.0):
    over = {} if pace is None else {"governor_reel_in_pace": pace}
    r = evaluate(["classical", "random", "zero"], "HaloDeployment", N, SEEDS, **over)
    print(f"## pace {pace}")
    print(r.to_markdown())
    sys.stdout.flush()
