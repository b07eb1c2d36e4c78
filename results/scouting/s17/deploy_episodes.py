"""Per-episode outcome of a deployment run's model on the validation seeds 5000-5031:
max spacing error, final lengths, final spin, Delta-v, halo deviation (the run's own env
overrides applied, as its validation did).  Usage: deploy_episodes.py MODEL.zip [N]"""
import json
import sys
from pathlib import Path

import numpy as np

from tether_gym.agents.evaluate import evaluate
from tether_gym.agents.sb3_policy import SB3Policy

path = Path(sys.argv[1])
n = int(sys.argv[2]) if len(sys.argv) > 2 else 32
meta = json.loads(path.with_suffix(".json").read_text())
over = meta.get("overrides") or {}
res = evaluate({"agent": SB3Policy.load(path)}, "HaloDeployment", n, 5000, **over)
eps = res.policies["agent"].episodes
sp = np.array([e.max_spacing_error_deg for e in eps])
fl = np.array([max(abs(np.array(e.final_tether_length_m) - 500.0)) for e in eps])
print(f"{path} ({n} validation episodes, overrides {over})")
print(f"success {np.mean([e.success for e in eps]):.0%}; max spacing error deg: median "
      f"{np.median(sp):.1f}, min {sp.min():.1f}, max {sp.max():.1f}; final |l - 500 m|: "
      f"median {np.median(fl):.1f} m, max {fl.max():.1f}; final spin median "
      f"{np.median([e.final_spin_nmean for e in eps]):.2f} n; halo max "
      f"{max(e.max_halo_deviation_km for e in eps):.1f} km; dv mean "
      f"{np.mean([e.delta_v_m_s for e in eps]):.3g} m/s; min tension "
      f"{min(e.min_tension_newton for e in eps):.3g} N")
