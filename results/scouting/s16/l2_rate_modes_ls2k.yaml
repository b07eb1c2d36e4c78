# s16 scouting: l2_rate_modes.yaml with the training envs' length scale at 2 km instead of
# 20 km (train_reward.length_scale_m; the task's own is 200 m).  Why: with 20 km the rate-modes
# agent met the waypoint and kept the spacing but missed the final 10 km +- 200 m by a median
# 0.84 km, an error e/(e + 20 km) hardly prices.  s12-s13 found a 2 km scale timid, but those
# runs trained through the rate-change map, which lost the spacing; this asks again with rate
# commands.
default:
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
  vf_coef: 0.5
  max_grad_norm: 0.5
  checkpoint_freq: 1000000
  n_eval_episodes: 100
  val_freq: 250000
  val_episodes: 32
  save_best: true
  residual: none
L2StaticReconfiguration:
  total_timesteps: 6000000.0
  action_frame: project
  reel_frame: modes
  reel_differential_scale: 0.1
  ent_coef: 0.005
  train_reward:
    length_scale_m: 2000.0
    quality_budget: 5.0
    length_weight: 1.0
    potential_budget: 1.0
    waypoint_budget: 3.0
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.0
