# One TQC recipe (sb3-contrib) for every tether-gym task, in RL Baselines3 Zoo's format:
#
#   python benchmarks/bench_rl_zoo.py --algo tqc --ids TetherGymPreview/HaloStationkeeping-v2
#
# The zoo uses the entry of the env id, else `default`.  Every task's entry is the default: one
# budget, 2e5 steps, about 30 minutes of training on this 2-core machine (the PPO recipe's).  Sources: "zoo" = rl-baselines3-zoo's hyperparams/tqc.yml, its
# tuned pybullet entries (HalfCheetahBulletEnv-v0 ...); "sac_v2" = configs/train/sac_v2.yaml,
# this project's SAC recipe, whose reasons carry over; "here" = reasoned on this project's envs.
default: &default
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  n_envs: 4                 # sac_v2: the off-policy cost is the gradient steps, not the env
  # here: the monitor files record each training episode's success (the zoo's own key)
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  # sac_v2: the env scales its observation; the per-step shaping is ~1e-3, so without reward
  # normalisation the automatic entropy term swamps the reward
  normalize: "dict(norm_obs=False, norm_reward=True)"
  learning_rate: !!float 7.3e-4   # zoo
  buffer_size: 300000       # zoo
  batch_size: 256           # zoo
  ent_coef: auto            # zoo
  gamma: 0.995              # here: 1/(1-gamma) = 200 steps, about half an episode (zoo: 0.98)
  tau: 0.02                 # zoo
  train_freq: 8             # sac_v2 (zoo: 64 with 64 gradient steps, on one env)
  gradient_steps: 8         # sac_v2: one per 4 transitions of the 4 envs
  learning_starts: 10000    # zoo
  use_sde: true             # zoo
  policy_kwargs: "dict(log_std_init=-3, net_arch=[256, 256])"
  # log_std_init: zoo; net_arch: sac_v2's (the zoo's [400, 300] is ~2x the CPU per step)

TetherGymPreview/HaloStationkeeping-v2:
  <<: *default
TetherGymPreview/HaloRetrieval-v2:
  <<: *default
TetherGymPreview/L2StaticReconfiguration-v2:
  <<: *default
TetherGymPreview/HaloDeployment-v2:
  <<: *default
