# One PPO recipe for every tether-gym task, in RL Baselines3 Zoo's format:
#
#   python -m rl_zoo3.train --algo ppo --env TetherGymPreview/HaloRetrieval-v2 \
#       --gym-packages tether_gym --conf-file hyperparams/ppo.yml --seed 0
#
# The zoo uses the entry of the env id, else `default`.  Each task's entry is the default with
# at most `n_timesteps` changed.  Sources: "SB3" = the PPO constructor's default in
# stable-baselines3 2.9; "zoo" = rl-baselines3-zoo's own hyperparams/ppo.yml, its
# continuous-control (pybullet/MuJoCo) entries; "here" = reasoned on this project's envs
# (episodes of 360-460 control steps, observations already scaled by the env).
default: &default
  n_envs: 16                # zoo (pybullet: 16)
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  # here: the monitor files record each training episode's success (the zoo's own key)
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  # here: the env scales its observation itself, so only the reward is normalised; a model
  # then acts on gym.make(id) as PPO.load returns it, with no VecNormalize file
  normalize: "dict(norm_obs=False, norm_reward=True)"
  n_steps: 512              # zoo (pybullet: 512); 16 x 512 = 8192 samples a rollout
  batch_size: 256           # zoo's range (64..256)
  n_epochs: 10              # SB3
  learning_rate: !!float 3e-4   # SB3
  gamma: 0.995              # here: 1/(1-gamma) = 200 steps, about half an episode (SB3: 0.99)
  gae_lambda: 0.95          # SB3
  clip_range: 0.2           # SB3
  ent_coef: 0.0             # SB3, zoo
  vf_coef: 0.5              # SB3
  max_grad_norm: 0.5        # SB3
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  # log_std_init: here, std 0.37 (SB3's 0, std 1, saturates half the [-1, 1] actions; zoo
  # uses -2 on pybullet); net_arch: SB3's

TetherGymPreview/HaloStationkeeping-v2:
  <<: *default
  n_timesteps: !!float 1e6   # here: the shortest task; configs/train/ppo_v2.yaml's budget
TetherGymPreview/HaloRetrieval-v2:
  <<: *default
TetherGymPreview/L2StaticReconfiguration-v2:
  <<: *default
TetherGymPreview/HaloDeployment-v2:
  <<: *default
  n_timesteps: !!float 4e6   # here: configs/train/ppo_v2.yaml's budget (seed 0 there: 3 % of
                             # its validation episodes at 7.5e5 steps, 50 % at 1e6)
