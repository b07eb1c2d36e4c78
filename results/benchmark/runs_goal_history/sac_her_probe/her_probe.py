"""A probe: SB3 SAC + HER on the goal dict, through SB3VecEnv and VecNormalize."""
import sys, time, json
import numpy as np, torch
torch.set_num_threads(1)
from stable_baselines3 import SAC, HerReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize
from tether_gym.envs.sb3 import SB3VecEnv
from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.agents.runner import run_policy_batch

steps = int(float(sys.argv[1])); out = sys.argv[2]; seed = int(sys.argv[3]) if len(sys.argv) > 3 else 0
venv = VecNormalize(SB3VecEnv("TetherGymPreview/HaloReconfiguration-v1", num_envs=4), norm_reward=False, gamma=0.99)
model = SAC("MultiInputPolicy", venv, replay_buffer_class=HerReplayBuffer,
            replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future", copy_info_dict=True),
            learning_starts=2000, batch_size=256, buffer_size=1_000_000, gamma=0.99, learning_rate=1e-3,
            policy_kwargs=dict(net_arch=[256, 256]), seed=seed, verbose=0)
val = TetherFormationVectorEnv(32, scenario="halo_reconfiguration", autoreset_mode="Disabled")
class P:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        a, _ = model.predict(venv.normalize_obs(obs), deterministic=True); return a, state
log = []
t0 = time.time(); chunk = 25_000
while model.num_timesteps < steps:
    model.learn(chunk, reset_num_timesteps=False)
    ev = run_policy_batch(P(), val, 5000)
    rate = float(np.mean([e.success for e in ev.episodes]))
    log.append(dict(steps=model.num_timesteps, minutes=(time.time() - t0) / 60, val_success=rate))
    print(log[-1], flush=True)
    json.dump(log, open(out, "w"), indent=1)
