"""Does the s8 gSDE station-keeping agent (env frame: it learned the orbit and scissors the
pair) keep the spacing when its thrust vector is projected on the tether line (the
``project`` action frame, agents/line_frame.py)?  Validation seeds 5000-5031; run from the
repository root: python results/scouting/s11/project_s8.py"""

from pathlib import Path

from tether_gym.agents.base import Policy
from tether_gym.agents.evaluate import evaluate
from tether_gym.agents.line_frame import LineFrameActions
from tether_gym.agents.sb3_policy import SB3Policy
from tether_gym.envs import load_scenario


class Projected(Policy):
    def __init__(self, base):
        cfg = load_scenario("halo_stationkeeping")
        super().__init__(cfg)
        self.base, self.frame = base, LineFrameActions.for_frame(cfg, "project")

    def act(self, obs, deterministic=True):
        return self.frame.to_env(obs, self.base.act(obs, deterministic))


run = Path("results/scouting/s8/HaloStationkeeping__ppo__0__20261216-163648")
ppo = SB3Policy.load(run / "model.zip")
result = evaluate({"s8 ppo (env frame)": ppo, "s8 ppo, thrust projected": Projected(ppo)},
                  "HaloStationkeeping", n_episodes=32, seed=5000)
print(result.to_markdown(mission=True))
