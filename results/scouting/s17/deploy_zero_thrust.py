"""Is it the thrust that loses the spacing?  A deployment model flown as trained and with its
thrust components zeroed, 32 validation episodes (the run's env overrides).
Usage: deploy_zero_thrust.py MODEL.zip"""
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from tether_gym.agents.evaluate import evaluate
from tether_gym.agents.sb3_policy import SB3Policy


class NoThrust:
    def __init__(self, policy):
        self.policy = policy

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        a, state = self.policy.predict(obs, state, episode_start, deterministic)
        a = np.array(a, copy=True)
        a[..., -3:] = 0.0
        return a, state


path = Path(sys.argv[1])
over = json.loads(path.with_suffix(".json").read_text()).get("overrides") or {}
res = evaluate({"as trained": SB3Policy.load(path),
                "thrust zeroed": NoThrust(SB3Policy.load(path))},
               "HaloDeployment", 32, 5000, **over)
for label, ev in res.policies.items():
    eps = ev.episodes
    sp = np.array([e.max_spacing_error_deg for e in eps])
    fl = np.array([max(abs(np.array(e.final_tether_length_m) - 500.0)) for e in eps])
    print(f"{label}: success {np.mean([e.success for e in eps]):.0%}; max spacing error median "
          f"{np.median(sp):.1f} deg (max {sp.max():.1f}); final |l - 500 m| median "
          f"{np.median(fl):.1f} m; halo max {max(e.max_halo_deviation_km for e in eps):.1f} km; "
          f"failures {dict(Counter(f for e in eps for f in e.failures))}")
