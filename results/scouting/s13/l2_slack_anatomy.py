"""Issue 10 part 4: what a tether is doing when random reels slacken it on the static round
trip.  Records, per step and tether, l, l', theta, theta' and the planar libration energy
E = theta'^2/2 + 6 sin^2 theta (n = 1; U_xx - U_yy = 12 at L2), and prints the state at slack.
Run from the repository root."""

import collections
import sys

import numpy as np
from gymnasium.vector import AutoresetMode

from tether_gym.envs.vector_env import TetherFormationVectorEnv

EPISODES = 100
mode = sys.argv[1] if len(sys.argv) > 1 else "random"
venv = TetherFormationVectorEnv(EPISODES, scenario="l2_static_reconfiguration",
                                autoreset_mode=AutoresetMode.DISABLED)
dec = venv._batch.observation_decoder()
rng = np.random.default_rng(0)
obs, _ = venv.reset(seed=0)
done = np.zeros(EPISODES, dtype=bool)
hist = []
reasons = [""] * EPISODES
end_step = np.zeros(EPISODES, int)
while not done.all():
    a = np.zeros((EPISODES, 5))
    if mode == "random":
        a[:, :2] = rng.uniform(-1.0, 1.0, (EPISODES, 2))
    else:
        a[:, :2] = rng.choice([-1.0, 1.0], (EPISODES, 2))
    d = dec.decode(obs)
    hist.append((d.tether_length_m.copy(), d.length_rate_m_s.copy(), d.theta_rad.copy(),
                 d.theta_dot_nmean.copy(), d.tension_newton.copy(), d.phi_rad.copy()))
    obs, _, term, trunc, info = venv.step(a)
    for i in np.flatnonzero((term | trunc) & ~done):
        reasons[i] = info["termination_reason"][i] or "truncated"
        end_step[i] = len(hist)
    done |= term | trunc
print(collections.Counter(reasons))
L, LD, TH, THD, T, PHI = (np.array(x) for x in zip(*hist, strict=True))
for b in np.flatnonzero(np.array(reasons) == "slack_tether")[:25]:
    k = end_step[b] - 1
    rows = []
    for j in range(max(0, k - 6), k + 1):
        th = TH[j, b]
        w = THD[j, b]
        E = 0.5 * w ** 2 + 6 * np.sin(th) ** 2
        rows.append(" ".join(f"l={L[j,b,i]:7.0f} ld={LD[j,b,i]:+.4f} th={np.degrees(th[i]):+6.1f} "
                             f"w={w[i]:+7.2f} E={E[i]:6.2f} phi={np.degrees(PHI[j,b,i]) - 90:+5.1f}"
                             for i in range(2)))
    print(f"episode {b}, slack after step {k} (day {0.5 * (k + 1):.1f})")
    print("\n".join("   " + r for r in rows))
