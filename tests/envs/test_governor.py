"""The tension governor (issue 10, part 4): random and bang-bang reel actions with zero thrust,
100 episodes per task, must not end in ``slack_tether``.

Measured (docs/environments.md, "The tension governor"): uniform random reels never slacken a
tether on the halo tasks; bang-bang reels still do on 8-9 % of the deployment and retrieval
episodes, and the static round trip slackens in 43-44 % of its random and bang-bang episodes
(tethers at the length floor with no angular momentum left; on the halo tasks the same 8-10
bang-bang episodes slacken with the governor off, so the governor does not cause them, nor
cure them). That the governor does keep a tether taut is shown where it binds: the paper's
exponential deployment slackens at ~424 d without it and never with it
(tests/agents/test_laws.py). Those cases are the issue's goal,
not met: they are marked ``xfail(strict=True)``, so the test fails if they start passing
unnoticed, and the goal is not lowered.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_gym.envs.vector_env import TetherFormationVectorEnv

EPISODES = 100

NOT_MET = pytest.mark.xfail(strict=True, reason="issue 10 part 4 goal not met: see docs")


def end_reasons(scenario: str, mode: str, seed: int = 0, **overrides) -> collections.Counter:
    venv = TetherFormationVectorEnv(EPISODES, scenario=scenario,
                                    autoreset_mode=AutoresetMode.DISABLED, **overrides)
    rng = np.random.default_rng(seed)
    venv.reset(seed=seed)
    n = venv.n_tethers
    done = np.zeros(EPISODES, dtype=bool)
    reasons: list[str] = [""] * EPISODES
    governed = 0.0
    while not done.all():
        a = np.zeros((EPISODES, n + 3))
        if mode == "random":
            a[:, :n] = rng.uniform(-1.0, 1.0, (EPISODES, n))
        else:
            a[:, :n] = rng.choice([-1.0, 1.0], (EPISODES, n))
        _, _, term, trunc, info = venv.step(a)
        governed += float(info["governor_engaged"][~done].sum())
        for i in np.flatnonzero((term | trunc) & ~done):
            reasons[i] = info["termination_reason"][i] or "truncated"
        done |= term | trunc
    out = collections.Counter(reasons)
    out["governed steps"] = int(governed)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("scenario, mode", [
    ("halo_stationkeeping", "random"),
    ("halo_deployment", "random"),
    ("halo_retrieval", "random"),
    ("halo_stationkeeping", "bang"),
    pytest.param("halo_deployment", "bang", marks=NOT_MET),
    pytest.param("halo_retrieval", "bang", marks=NOT_MET),
    pytest.param("l2_static_reconfiguration", "random", marks=NOT_MET),
    pytest.param("l2_static_reconfiguration", "bang", marks=NOT_MET),
])
def test_no_slack_under_random_reels(scenario, mode):
    reasons = end_reasons(scenario, mode)
    assert reasons["slack_tether"] == 0, reasons
