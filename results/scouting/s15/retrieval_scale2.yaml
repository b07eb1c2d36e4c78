# s15 scouting: the committed HaloRetrieval block (configs/train/ppo.yaml at e5d1b8a) with the
# training envs' length scale at 2 m instead of the task's 5 m (train_reward.length_scale_m; the
# final tolerance is 1 m).  The committed block's seeds 1 and 2 and the rebuild of seed 0 end
# 1.6-2.2 m off on average and fail on the final length; the length badness
# min(1, e/leg)/2 + e/(e + scale)/2 has slope 1/(2 scale) at e = 0: 0.1 per m at 5 m, 0.25 at 2 m.
# Seed 1 (21 % with the committed block).
default:
  total_timesteps: 10000000.0
  n_envs: 16
  policy: MlpPolicy
  norm_obs: true
  norm_reward: true
  learning_rate: 0.0003
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.0
  checkpoint_freq: 1000000
  n_eval_episodes: 100
  val_freq: 250000
  val_episodes: 32
  save_best: true
  residual: none
HaloRetrieval:
  total_timesteps: 4000000.0
  ent_coef: 0.005
  train_reward:
    quality_budget: 5.0
    length_weight: 1.0
    length_scale_m: 2.0
